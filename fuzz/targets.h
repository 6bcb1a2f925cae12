// The fuzz targets' bodies: each feeds one input to one of our readers of user files and accepts
// an Error (the readers' way of refusing bad input) but nothing else: a crash, a hang, another
// exception or a sanitizer report is a bug. Built as libFuzzer binaries by the `fuzz` preset
// (clang) and replayed over the committed corpora by `fuzz_corpus_test` in every build.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cad2skill::fuzz {

struct Target {
  std::string name;  // also the corpus folder under fuzz/corpus/
  void (*run)(const std::uint8_t* data, std::size_t size);
};

// Every target: config (the strict YAML loader and the scene section), scene_json (scene
// records), obb_line (a YOLO-OBB label line), data_yaml (an Ultralytics data.yaml), ply (the PLY
// header and body check in front of assimp), image (the JPEG/PNG check in front of the decoders),
// dmp_json (a fitted DMP), bag (the ROS1 bag reader: index, chunks, messages).
const std::vector<Target>& Targets();

// Runs target `name` on one input (for the libFuzzer entry points).
void Run(const std::string& name, const std::uint8_t* data, std::size_t size);

}  // namespace cad2skill::fuzz
