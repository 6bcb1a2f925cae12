#include "train_export/pretrained.h"

#include <cstdlib>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/sha256.h"

namespace cad2skill::train_export {
namespace fs = std::filesystem;

fs::path ModelsDir() {
  if (const char* env = std::getenv("CAD2SKILL_MODELS_DIR"); env && *env) return env;
  return fs::path(CAD2SKILL_MODELS_DIR);
}

fs::path PretrainedWeightsPath(const std::string& model) {
  return ModelsDir() / fmt::format("yolov8{}-obb-shapes.pt", model);
}

ModelManifest ReadManifest(const fs::path& json) {
  if (!fs::exists(json)) throw Error("model manifest not found: " + json.string());
  ModelManifest m;
  try {
    const auto j = nlohmann::json::parse(ReadFile(json));
    m.file = j.at("file").get<std::string>();
    m.sha256 = j.at("sha256").get<std::string>();
    m.bytes = j.at("bytes").get<std::uint64_t>();
    m.model = j.at("model").get<std::string>();
    m.classes = j.at("classes").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(json.string() + ": not a model manifest (" + e.what() + ")");
  }
  return m;
}

void VerifyAgainstManifest(const fs::path& weights) {
  fs::path json = weights;
  json.replace_extension(".json");
  const ModelManifest m = ReadManifest(json);
  if (m.file != weights.filename().string())
    throw Error(fmt::format("{}: describes '{}', not '{}'", json.string(), m.file,
                            weights.filename().string()));
  if (!fs::exists(weights)) throw Error("pretrained weights not found: " + weights.string());
  const auto bytes = fs::file_size(weights);
  const std::string sha = Sha256File(weights);
  if (bytes != m.bytes || sha != m.sha256)
    throw Error(fmt::format(
        "{}: {} bytes, sha256 {}, but its manifest {} says {} bytes, sha256 {} (a damaged or "
        "replaced file: restore it from the repository or remake it with bench/pretrain.sh)",
        weights.string(), bytes, sha, json.string(), m.bytes, m.sha256));
}

fs::path ResolveStartWeights(const std::string& weights, const std::string& model) {
  if (weights.empty() || weights == "none") return {};
  if (weights == "pretrained" || weights == "auto") {
    const fs::path p = PretrainedWeightsPath(model);
    if (!fs::exists(p)) {
      if (weights == "auto") {
        log::Info("train: no pretrained weights ship for model '{}' ({}); random weights", model,
                  p.string());
        return {};
      }
      throw Error(fmt::format(
          "--weights pretrained: no pretrained weights for model '{}' ({} does not exist; "
          "weights ship for model n; bench/pretrain.sh makes them)",
          model, p.string()));
    }
    VerifyAgainstManifest(p);
    return p;
  }
  if (!fs::exists(weights))
    throw Error("--weights " + weights + ": no such checkpoint (or: none, pretrained, auto)");
  return weights;
}

}  // namespace cad2skill::train_export
