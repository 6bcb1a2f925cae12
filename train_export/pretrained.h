// The detector's pretrained weights that ship in the repository (assets/models/, made by
// bench/pretrain.sh): where a model scale's file is, the manifest that describes it, and what
// `train --weights` and the pipeline's `train.weights` name. No torch types in this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace cad2skill::train_export {

// $CAD2SKILL_MODELS_DIR when set, else the source tree's assets/models.
std::filesystem::path ModelsDir();

// The shipped start weights of a model scale (yolov8{model}-obb-shapes.pt under ModelsDir()),
// whether or not the file exists.
std::filesystem::path PretrainedWeightsPath(const std::string& model);

// The manifest beside a weights file (same name, .json): how the file was made and its checksum.
struct ModelManifest {
  std::string file;    // the weights' file name
  std::string sha256;  // lower-case hex
  std::uint64_t bytes = 0;
  std::string model;                 // scale: n, s, m
  std::vector<std::string> classes;  // the pretraining classes (the class head's size)
};
ModelManifest ReadManifest(const std::filesystem::path& json);

// Throws Error naming the file when its size or sha256 differ from its manifest's, or the
// manifest is missing or unreadable.
void VerifyAgainstManifest(const std::filesystem::path& weights);

// What --weights names, as the checkpoint to start from (empty: random weights):
//   "none" or ""  random weights;
//   "pretrained"  the shipped weights of `model`, verified against its manifest (an error when
//                 none ship for that scale);
//   "auto"        "pretrained" when weights ship for `model`, else "none";
//   anything else a checkpoint path, which must exist.
std::filesystem::path ResolveStartWeights(const std::string& weights, const std::string& model);

}  // namespace cad2skill::train_export
