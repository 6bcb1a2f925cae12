#include "train_export/torch/yolo_net.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cad2skill::train_export {

int NetSpec::Channels(int c) const {
  const double scaled = std::min(c, max_channels) * width;
  return static_cast<int>(std::ceil(scaled / 8.0) * 8);
}

int NetSpec::Depth(int n) const {
  return n > 1 ? std::max(static_cast<int>(std::lround(n * depth)), 1) : n;
}

ConvBnImpl::ConvBnImpl(int c1, int c2, int k, int s) {
  conv = register_module(
      "conv",
      torch::nn::Conv2d(torch::nn::Conv2dOptions(c1, c2, k).stride(s).padding(k / 2).bias(false)));
  bn = register_module(
      "bn", torch::nn::BatchNorm2d(torch::nn::BatchNorm2dOptions(c2).eps(1e-3).momentum(0.03)));
}

torch::Tensor ConvBnImpl::forward(const torch::Tensor& x) { return torch::silu(bn(conv(x))); }

BottleneckImpl::BottleneckImpl(int c, bool shortcut) : add(shortcut) {
  cv1 = register_module("cv1", ConvBn(c, c, 3, 1));
  cv2 = register_module("cv2", ConvBn(c, c, 3, 1));
}

torch::Tensor BottleneckImpl::forward(const torch::Tensor& x) {
  auto y = cv2(cv1(x));
  return add ? x + y : y;
}

C2fImpl::C2fImpl(int c1, int c2, int n, bool shortcut) : c(c2 / 2) {
  cv1 = register_module("cv1", ConvBn(c1, 2 * c, 1, 1));
  cv2 = register_module("cv2", ConvBn((2 + n) * c, c2, 1, 1));
  for (int i = 0; i < n; ++i)
    m.push_back(register_module("m" + std::to_string(i), Bottleneck(c, shortcut)));
}

torch::Tensor C2fImpl::forward(const torch::Tensor& x) {
  auto halves = cv1(x).chunk(2, 1);
  std::vector<torch::Tensor> parts = {halves[0], halves[1]};
  for (auto& b : m) parts.push_back(b(parts.back()));
  return cv2(torch::cat(parts, 1));
}

SppfImpl::SppfImpl(int c1, int c2) {
  cv1 = register_module("cv1", ConvBn(c1, c1 / 2, 1, 1));
  cv2 = register_module("cv2", ConvBn(c1 / 2 * 4, c2, 1, 1));
}

torch::Tensor SppfImpl::forward(const torch::Tensor& x) {
  auto y = cv1(x);
  auto opts = torch::nn::functional::MaxPool2dFuncOptions(5).stride(1).padding(2);
  auto y1 = torch::nn::functional::max_pool2d(y, opts);
  auto y2 = torch::nn::functional::max_pool2d(y1, opts);
  auto y3 = torch::nn::functional::max_pool2d(y2, opts);
  return cv2(torch::cat({y, y1, y2, y3}, 1));
}

BranchImpl::BranchImpl(int c1, int c_mid, int c_out) {
  a = register_module("a", ConvBn(c1, c_mid, 3, 1));
  b = register_module("b", ConvBn(c_mid, c_mid, 3, 1));
  out = register_module("out", torch::nn::Conv2d(torch::nn::Conv2dOptions(c_mid, c_out, 1)));
}

torch::Tensor BranchImpl::forward(const torch::Tensor& x) { return out(b(a(x))); }

YoloObbImpl::YoloObbImpl(const NetSpec& s) : spec(s) {
  const int c16 = s.Channels(64), c32 = s.Channels(128), c64 = s.Channels(256),
            c128 = s.Channels(512), c256 = s.Channels(1024);
  b0 = register_module("b0", ConvBn(3, c16, 3, 2));
  b1 = register_module("b1", ConvBn(c16, c32, 3, 2));
  b2 = register_module("b2", C2f(c32, c32, s.Depth(3), true));
  b3 = register_module("b3", ConvBn(c32, c64, 3, 2));
  b4 = register_module("b4", C2f(c64, c64, s.Depth(6), true));
  b5 = register_module("b5", ConvBn(c64, c128, 3, 2));
  b6 = register_module("b6", C2f(c128, c128, s.Depth(6), true));
  b7 = register_module("b7", ConvBn(c128, c256, 3, 2));
  b8 = register_module("b8", C2f(c256, c256, s.Depth(3), true));
  b9 = register_module("b9", Sppf(c256, c256));
  h12 = register_module("h12", C2f(c256 + c128, c128, s.Depth(3), false));
  h15 = register_module("h15", C2f(c128 + c64, c64, s.Depth(3), false));
  h16 = register_module("h16", ConvBn(c64, c64, 3, 2));
  h18 = register_module("h18", C2f(c64 + c128, c128, s.Depth(3), false));
  h19 = register_module("h19", ConvBn(c128, c128, 3, 2));
  h21 = register_module("h21", C2f(c128 + c256, c256, s.Depth(3), false));
  const int ch[3] = {c64, c128, c256};
  const int nc = s.num_classes;
  const int c2 = std::max({16, ch[0] / 4, s.reg_max * 4});
  const int c3 = std::max(ch[0], std::min(nc, 100));
  const int c4 = std::max(ch[0] / 4, 1);
  for (int i = 0; i < 3; ++i) {
    box.push_back(register_module("box" + std::to_string(i), Branch(ch[i], c2, 4 * s.reg_max)));
    cls.push_back(register_module("cls" + std::to_string(i), Branch(ch[i], c3, nc)));
    ang.push_back(register_module("ang" + std::to_string(i), Branch(ch[i], c4, 1)));
  }
  InitBiases();
}

void YoloObbImpl::InitBiases(int image_size) {
  torch::NoGradGuard no_grad;
  const int strides[3] = {8, 16, 32};
  for (int i = 0; i < 3; ++i) {
    box[static_cast<std::size_t>(i)]->out->bias.fill_(1.0);
    const double b = std::log(5.0 / spec.num_classes /
                              std::pow(static_cast<double>(image_size) / strides[i], 2));
    cls[static_cast<std::size_t>(i)]->out->bias.fill_(b);
  }
}

HeadOutputs YoloObbImpl::forward(const torch::Tensor& images) {
  auto up = [](const torch::Tensor& t) {
    return torch::nn::functional::interpolate(t, torch::nn::functional::InterpolateFuncOptions()
                                                     .scale_factor(std::vector<double>{2, 2})
                                                     .mode(torch::kNearest));
  };
  auto x = b2(b1(b0(images)));
  const auto p3 = b4(b3(x));
  const auto p4 = b6(b5(p3));
  const auto p5 = b9(b8(b7(p4)));
  const auto n12 = h12(torch::cat({up(p5), p4}, 1));
  const auto o3 = h15(torch::cat({up(n12), p3}, 1));
  const auto o4 = h18(torch::cat({h16(o3), n12}, 1));
  const auto o5 = h21(torch::cat({h19(o4), p5}, 1));
  HeadOutputs out;
  const torch::Tensor feats[3] = {o3, o4, o5};
  for (std::size_t i = 0; i < 3; ++i) {
    out.box.push_back(box[i](feats[i]));
    out.cls.push_back(cls[i](feats[i]));
    out.angle.push_back(ang[i](feats[i]));
  }
  return out;
}

void MakeAnchors(int image_size, torch::Tensor& points, torch::Tensor& strides) {
  std::vector<torch::Tensor> p, s;
  for (int stride : {8, 16, 32}) {
    const int g = image_size / stride;
    auto r = torch::arange(g, torch::kFloat32) + 0.5;
    auto grid = torch::meshgrid({r, r}, "ij");  // (y, x)
    p.push_back(torch::stack({grid[1].reshape({-1}), grid[0].reshape({-1})}, 1));
    s.push_back(torch::full({g * g, 1}, static_cast<float>(stride)));
  }
  points = torch::cat(p, 0);
  strides = torch::cat(s, 0);
}

torch::Tensor YoloObbImpl::Decode(const HeadOutputs& out, int image_size) const {
  const int64_t b = out.box[0].size(0);
  const int rm = spec.reg_max;
  std::vector<torch::Tensor> boxes, scores, angles;
  for (std::size_t i = 0; i < 3; ++i) {
    boxes.push_back(out.box[i].reshape({b, 4 * rm, -1}));
    scores.push_back(out.cls[i].reshape({b, spec.num_classes, -1}));
    angles.push_back(out.angle[i].reshape({b, 1, -1}));
  }
  auto dist_logits = torch::cat(boxes, 2);  // (B, 64, N)
  const int64_t n = dist_logits.size(2);
  auto proj = torch::arange(rm, torch::kFloat32).to(dist_logits.device());
  auto dist =
      (dist_logits.view({b, 4, rm, n}).softmax(2) * proj.view({1, 1, rm, 1})).sum(2);  // (B, 4, N)
  auto angle = (torch::cat(angles, 2).sigmoid() - 0.25) * std::numbers::pi;            // (B, 1, N)
  torch::Tensor points, strides;
  MakeAnchors(image_size, points, strides);
  points = points.t().unsqueeze(0).to(dist.device());    // (1, 2, N)
  strides = strides.t().unsqueeze(0).to(dist.device());  // (1, 1, N)
  auto lt = dist.slice(1, 0, 2), rb = dist.slice(1, 2, 4);
  auto off = (rb - lt) / 2;
  auto xf = off.slice(1, 0, 1), yf = off.slice(1, 1, 2);
  auto cs = angle.cos(), sn = angle.sin();
  auto xy = torch::cat({xf * cs - yf * sn, xf * sn + yf * cs}, 1) + points;
  auto xywh = torch::cat({xy, lt + rb}, 1) * strides;
  return torch::cat({xywh, torch::cat(scores, 2).sigmoid(), angle}, 1);
}

namespace {

detect::ConvWeights Fold(ConvBnImpl& m) {
  torch::NoGradGuard no_grad;
  auto w = m.conv->weight.detach().to(torch::kCPU);
  auto scale =
      m.bn->weight.detach() / torch::sqrt(m.bn->running_var.detach() + m.bn->options.eps());
  auto folded_w = (w * scale.view({-1, 1, 1, 1})).contiguous();
  auto folded_b = (m.bn->bias.detach() - m.bn->running_mean.detach() * scale).contiguous();
  detect::ConvWeights f;
  f.shape.assign(folded_w.sizes().begin(), folded_w.sizes().end());
  f.weight.assign(folded_w.data_ptr<float>(), folded_w.data_ptr<float>() + folded_w.numel());
  f.bias.assign(folded_b.data_ptr<float>(), folded_b.data_ptr<float>() + folded_b.numel());
  return f;
}

detect::ConvWeights Plain(torch::nn::Conv2dImpl& m) {
  auto w = m.weight.detach().contiguous();
  auto b = m.bias.detach().contiguous();
  detect::ConvWeights f;
  f.shape.assign(w.sizes().begin(), w.sizes().end());
  f.weight.assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
  f.bias.assign(b.data_ptr<float>(), b.data_ptr<float>() + b.numel());
  return f;
}

void AddC2f(C2fImpl& m, std::vector<detect::ConvWeights>& out) {
  out.push_back(Fold(*m.cv1));
  for (auto& b : m.m) {
    out.push_back(Fold(*b->cv1));
    out.push_back(Fold(*b->cv2));
  }
  out.push_back(Fold(*m.cv2));
}

}  // namespace

std::vector<detect::ConvWeights> FoldedConvsInGraphOrder(YoloObbImpl& n) {
  std::vector<detect::ConvWeights> out;
  out.push_back(Fold(*n.b0));
  out.push_back(Fold(*n.b1));
  AddC2f(*n.b2, out);
  out.push_back(Fold(*n.b3));
  AddC2f(*n.b4, out);
  out.push_back(Fold(*n.b5));
  AddC2f(*n.b6, out);
  out.push_back(Fold(*n.b7));
  AddC2f(*n.b8, out);
  out.push_back(Fold(*n.b9->cv1));
  out.push_back(Fold(*n.b9->cv2));
  AddC2f(*n.h12, out);
  AddC2f(*n.h15, out);
  out.push_back(Fold(*n.h16));
  AddC2f(*n.h18, out);
  out.push_back(Fold(*n.h19));
  AddC2f(*n.h21, out);
  for (std::size_t i = 0; i < 3; ++i) {
    for (Branch* br : {&n.box[i], &n.cls[i], &n.ang[i]}) {
      out.push_back(Fold(*(*br)->a));
      out.push_back(Fold(*(*br)->b));
      out.push_back(Plain(*(*br)->out));
    }
  }
  return out;
}

void ToChannelsLast(torch::nn::Module& net) {
  torch::NoGradGuard no_grad;
  for (auto& p : net.parameters())
    if (p.dim() == 4) p.set_data(p.contiguous(torch::MemoryFormat::ChannelsLast));
  for (auto& b : net.buffers())
    if (b.dim() == 4) b.set_data(b.contiguous(torch::MemoryFormat::ChannelsLast));
}

}  // namespace cad2skill::train_export
