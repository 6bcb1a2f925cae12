// The YOLOv8 OBB detector in libtorch (internal header: includes torch; only train_export's own
// sources and tests include it). The layer order and shapes are those of detect/onnx_builder's
// YoloGraphSpec, so a trained net exports into the same ONNX graph.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "detect/onnx_builder.h"

namespace cad2skill::train_export {

struct NetSpec {
  int num_classes = 1;
  double width = 0.25;  // n
  double depth = 0.33;
  int max_channels = 1024;
  int reg_max = 16;
  int Channels(int c) const;
  int Depth(int n) const;
};

// Conv2d (no bias) + BatchNorm + SiLU.
struct ConvBnImpl : torch::nn::Module {
  ConvBnImpl(int c1, int c2, int k, int s);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(ConvBn);

struct BottleneckImpl : torch::nn::Module {
  BottleneckImpl(int c, bool shortcut);
  torch::Tensor forward(const torch::Tensor& x);
  ConvBn cv1{nullptr}, cv2{nullptr};
  bool add;
};
TORCH_MODULE(Bottleneck);

struct C2fImpl : torch::nn::Module {
  C2fImpl(int c1, int c2, int n, bool shortcut);
  torch::Tensor forward(const torch::Tensor& x);
  ConvBn cv1{nullptr}, cv2{nullptr};
  std::vector<Bottleneck> m;
  int c;
};
TORCH_MODULE(C2f);

struct SppfImpl : torch::nn::Module {
  SppfImpl(int c1, int c2);
  torch::Tensor forward(const torch::Tensor& x);
  ConvBn cv1{nullptr}, cv2{nullptr};
};
TORCH_MODULE(Sppf);

// One head branch: ConvBn, ConvBn, Conv2d (with bias).
struct BranchImpl : torch::nn::Module {
  BranchImpl(int c1, int c_mid, int c_out);
  torch::Tensor forward(const torch::Tensor& x);
  ConvBn a{nullptr}, b{nullptr};
  torch::nn::Conv2d out{nullptr};
};
TORCH_MODULE(Branch);

// Raw head outputs per level (strides 8, 16, 32): box distribution logits (B, 4 reg_max, H, W),
// class logits (B, nc, H, W), angle logits (B, 1, H, W).
struct HeadOutputs {
  std::vector<torch::Tensor> box, cls, angle;
};

struct YoloObbImpl : torch::nn::Module {
  explicit YoloObbImpl(const NetSpec& spec);
  HeadOutputs forward(const torch::Tensor& images);
  // The exported contract: (B, 4 + nc + 1, N) with boxes in input pixels, sigmoid scores and
  // the angle in radians.
  torch::Tensor Decode(const HeadOutputs& out, int image_size) const;
  // Ultralytics' bias initialisation for the box and class outputs.
  void InitBiases(int image_size = 640);

  NetSpec spec;
  ConvBn b0{nullptr}, b1{nullptr}, b3{nullptr}, b5{nullptr}, b7{nullptr};
  C2f b2{nullptr}, b4{nullptr}, b6{nullptr}, b8{nullptr};
  Sppf b9{nullptr};
  C2f h12{nullptr}, h15{nullptr}, h18{nullptr}, h21{nullptr};
  ConvBn h16{nullptr}, h19{nullptr};
  std::vector<Branch> box, cls, ang;
};
TORCH_MODULE(YoloObb);

// Every convolution in the order detect::BuildYoloGraph writes them, with batch norm folded in.
std::vector<detect::ConvWeights> FoldedConvsInGraphOrder(YoloObbImpl& net);

// Anchor centres (N, 2) in grid units (x + 0.5) and strides (N, 1), levels in order.
void MakeAnchors(int image_size, torch::Tensor& points, torch::Tensor& strides);

// Every 4-D weight (and buffer) in channels-last layout, which oneDNN's CPU convolutions run
// faster here (forward + backward of a batch of 16 at 320: 0.85 s -> 0.61 s on 2 threads).
void ToChannelsLast(torch::nn::Module& net);

}  // namespace cad2skill::train_export
