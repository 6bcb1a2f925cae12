// An ONNX model file as the detector runtime sees it: parsed with libonnx, its inputs, outputs
// and metadata described, and the export patterns that OpenCV 4.6's importer cannot run
// rewritten into equivalent ones.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace onnx {
class ModelProto;
}

namespace cad2skill::detect {

struct TensorInfo {
  std::string name;
  std::vector<std::int64_t> shape;     // -1 for a symbolic or unknown dimension
  std::vector<std::string> dim_names;  // symbolic names where the dimension is dynamic
  bool IsStatic() const;
  std::string ShapeString() const;  // "(1, 3, 640, 640)" or "(1, 3, height, width)"
};

struct OnnxModelInfo {
  std::vector<TensorInfo> inputs, outputs;
  std::map<std::string, std::string> metadata;
  std::int64_t opset = 0;
  std::string Describe() const;  // "inputs images (1, 3, 640, 640); outputs output0 (1, 11, 8400)"
};

class OnnxModel {
 public:
  // Throws cad2skill::Error naming the file when it is missing, unreadable or not ONNX.
  static OnnxModel Load(const std::filesystem::path& path);
  static OnnxModel FromBytes(const std::string& bytes, const std::string& source);

  OnnxModel(OnnxModel&&) noexcept;
  OnnxModel& operator=(OnnxModel&&) noexcept;
  ~OnnxModel();

  const std::string& source() const { return source_; }
  OnnxModelInfo Info() const;

  // Rewrites, keeping the numbers identical: drops Identity nodes, folds integer shape
  // computations (Shape -> Gather -> ... -> Slice) into constants so slices are static, and expands
  // constants that broadcast over a leading or middle axis ((1, N) or (1, 1, N) against
  // (1, 4, N)) to the full shape. Returns one line per kind of change made.
  std::vector<std::string> PatchForOpenCv();

  std::string Serialize() const;
  const onnx::ModelProto& proto() const { return *model_; }

 private:
  OnnxModel(std::unique_ptr<onnx::ModelProto> model, std::string source);
  std::unique_ptr<onnx::ModelProto> model_;
  std::string source_;
};

// Parses the Python literals Ultralytics writes into metadata: names "{0: 'a', 1: 'b'}" (or a
// list "['a', 'b']") and imgsz "[640, 640]". Throws on malformed text.
std::vector<std::string> ParseNamesMetadata(const std::string& text);
std::vector<int> ParseIntList(const std::string& text);

}  // namespace cad2skill::detect
