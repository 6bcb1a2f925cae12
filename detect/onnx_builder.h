// Builds ONNX graphs in C++ with libonnx's protobuf classes: a small graph builder (inputs,
// initializers, nodes, metadata) and the YOLOv8 detector graph as Ultralytics exports it. Tests
// build their own models with it (no downloads); the benchmark builds a YOLOv8n-sized network;
// the trainer's exporter writes its weights through the same builder.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

namespace onnx {
class ModelProto;
}

namespace cad2skill::detect {

using OnnxAttribute =
    std::variant<std::int64_t, float, std::string, std::vector<std::int64_t>, std::vector<float>>;

class OnnxGraphBuilder {
 public:
  explicit OnnxGraphBuilder(std::string graph_name = "graph", int opset = 12);
  ~OnnxGraphBuilder();
  OnnxGraphBuilder(const OnnxGraphBuilder&) = delete;
  OnnxGraphBuilder& operator=(const OnnxGraphBuilder&) = delete;

  // A float input; a dimension < 0 is written as a symbolic (dynamic) axis.
  void Input(const std::string& name, const std::vector<std::int64_t>& shape);
  void Output(const std::string& name, const std::vector<std::int64_t>& shape);
  std::string Initializer(const std::string& name, const std::vector<std::int64_t>& shape,
                          const std::vector<float>& values);
  std::string InitializerInt64(const std::string& name, const std::vector<std::int64_t>& shape,
                               const std::vector<std::int64_t>& values);
  // Adds a node and returns its first output. Outputs default to one unique name.
  std::string Node(const std::string& op, const std::vector<std::string>& inputs,
                   const std::map<std::string, OnnxAttribute>& attributes = {},
                   std::vector<std::string> outputs = {});
  std::vector<std::string> NodeOutputs(const std::string& op,
                                       const std::vector<std::string>& inputs, int num_outputs,
                                       const std::map<std::string, OnnxAttribute>& attributes = {});
  void Metadata(const std::string& key, const std::string& value);
  std::string UniqueName(const std::string& prefix);

  const onnx::ModelProto& model() const { return *model_; }
  std::string Serialize() const;

 private:
  std::unique_ptr<onnx::ModelProto> model_;
  int counter_ = 0;
};

// The YOLOv8 detector as `yolo export format=onnx opset=12 dynamic=False` writes it: C2f/CSP
// backbone, SPPF, PAN neck, decoupled head with DFL box regression, for OBB an angle branch
// ((sigmoid - 0.25) pi), and the box decode in the graph. Weights are given (a trained net,
// batch norm folded) or a seeded random initialisation (class biases as Ultralytics sets them).
// One convolution's parameters (batch norm folded in): weight (c2, c1, k, k) and bias (c2).
struct ConvWeights {
  std::vector<std::int64_t> shape;
  std::vector<float> weight, bias;
};

struct YoloGraphSpec {
  int num_classes = 1;
  int image_size = 640;
  double width = 0.25;  // yolov8n
  double depth = 0.33;
  int max_channels = 1024;
  bool obb = true;
  std::vector<std::string> names;  // metadata; class<i> when empty
  std::uint64_t seed = 1;
  // Trained weights, one per convolution in the order the graph is written (backbone, neck,
  // then per level the box, class and angle branches); empty: seeded random weights.
  std::vector<ConvWeights> weights;
  // Export patterns that stock Ultralytics files contain and OpenCV 4.6 cannot run.
  bool stride_as_row = true;      // strides as a (1, N) constant multiplying (1, 4, N)
  bool chunk_as_slices = false;   // C2f's chunk() as Shape -> Gather -> Div -> Slice
  bool identity_weights = false;  // repeated initializers routed through Identity nodes
};

// Number of anchors (sum over strides 8, 16, 32 of (H/s)(W/s)).
int NumAnchors(int image_size);

std::string BuildYoloGraph(const YoloGraphSpec& spec);

}  // namespace cad2skill::detect
