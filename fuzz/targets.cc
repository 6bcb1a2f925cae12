#include "fuzz/targets.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "assets/import_guard.h"
#include "assets/mesh_loader.h"
#include "core/config.h"
#include "core/error.h"
#include "core/image_check.h"
#include "detect/dataset.h"
#include "detect/onnx_model.h"
#include "dmp/dmp.h"
#include "recording/bag.h"
#include "scene/scene_config.h"
#include "scene/scene_record.h"
#include "task/task_model.h"

namespace cad2skill::fuzz {
namespace {

std::string Text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// The file readers take paths: the input goes to a per-process file first.
std::filesystem::path AsFile(const std::uint8_t* data, std::size_t size, const char* ext) {
  const auto file = std::filesystem::temp_directory_path() /
                    ("cad2skill_fuzz_" + std::to_string(::getpid()) + ext);
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return file;
}

template <typename Fn>
void Refusing(Fn&& fn) {
  try {
    fn();
  } catch (const Error&) {
    // A clear refusal is the expected answer to bad input.
  }
}

void Config(const std::uint8_t* data, std::size_t size) {
  Refusing([&] {
    auto doc = ConfigDocument::LoadString(Text(data, size), "fuzz.yaml");
    auto root = doc.Root();
    scene::ReadSceneSpec(root);
    doc.ThrowIfErrors();
  });
}

void SceneJson(const std::uint8_t* data, std::size_t size) {
  Refusing([&] { scene::SceneFromJson(Text(data, size), "scene_0000.json"); });
}

void ObbLine(const std::uint8_t* data, std::size_t size) {
  const auto file = AsFile(data, size, ".txt");
  Refusing([&] { detect::ReadObbCorners(file, 6); });
  Refusing([&] { detect::ReadObbLabels(file, 640, 480, 6); });
}

void DataYaml(const std::uint8_t* data, std::size_t size) {
  const auto file = AsFile(data, size, ".yaml");
  Refusing([&] { detect::ReadDataYaml(file, ""); });
}

// A PLY through the loader: the header check, then (for what passes it) assimp's import in
// the crash guard's child process, then the loader's own checks of what came back.
void Ply(const std::uint8_t* data, std::size_t size) {
  const auto file = AsFile(data, size, ".ply");
  Refusing([&] {
    assets::CheckPlyHeader(file);
    assets::LoadOptions options;
    options.unit = assets::Unit::kMetre;
    options.import_timeout_s = 5;
    assets::LoadMesh(file, options);
  });
}

void Image(const std::uint8_t* data, std::size_t size) {
  const auto file = AsFile(data, size, ".img");
  Refusing([&] { CheckImageFile(file); });
}

void DmpJson(const std::uint8_t* data, std::size_t size) {
  Refusing([&] { dmp::Dmp::FromJson(Text(data, size), "dmp.json"); });
}

// A ROS1 bag: the index, then every message of every connection (at most 64 in all).
void Bag(const std::uint8_t* data, std::size_t size) {
  const auto file = AsFile(data, size, ".bag");
  Refusing([&] {
    recording::BagReader bag(file);
    int read = 0;
    for (const auto& c : bag.connections()) {
      for (const auto& m : bag.messages(c.id)) {
        if (read++ == 64) return;
        bag.Read(m);
      }
    }
  });
}

// A task model (imitate's task.json, what `plan` reads): the reader, and the writer on what it
// accepted must give a file that reads back.
void TaskJson(const std::uint8_t* data, std::size_t size) {
  Refusing([&] {
    const auto task = task::TaskModel::FromJson(Text(data, size), "task.json");
    task::TaskModel::FromJson(task.ToJson(), "task.json (written back)");
  });
}

// A dataset's manifest.json (what `finalize` and a resumed `generate` read), and a round trip.
void ManifestJson(const std::uint8_t* data, std::size_t size) {
  Refusing([&] {
    const auto m = scene::ManifestFromJson(Text(data, size), "manifest.json");
    scene::ManifestFromJson(scene::ManifestToJson(m), "manifest.json (written back)");
  });
}

// An ONNX file as the detector loads it: parsed, described, its metadata read and the graph
// rewritten for OpenCV (the graph's own code; OpenCV's importer is not ours to fuzz).
void Onnx(const std::uint8_t* data, std::size_t size) {
  Refusing([&] {
    auto model = detect::OnnxModel::FromBytes(Text(data, size), "model.onnx");
    const auto info = model.Info();
    info.Describe();
    if (const auto it = info.metadata.find("names"); it != info.metadata.end())
      detect::ParseNamesMetadata(it->second);
    if (const auto it = info.metadata.find("imgsz"); it != info.metadata.end())
      detect::ParseIntList(it->second);
    model.PatchForOpenCv();
    model.Serialize();
  });
}

}  // namespace

const std::vector<Target>& Targets() {
  static const std::vector<Target> kTargets = {{"config", Config},
                                               {"scene_json", SceneJson},
                                               {"obb_line", ObbLine},
                                               {"data_yaml", DataYaml},
                                               {"ply", Ply},
                                               {"image", Image},
                                               {"dmp_json", DmpJson},
                                               {"bag", Bag},
                                               {"task_json", TaskJson},
                                               {"manifest_json", ManifestJson},
                                               {"onnx", Onnx}};
  return kTargets;
}

void Run(const std::string& name, const std::uint8_t* data, std::size_t size) {
  for (const auto& t : Targets()) {
    if (t.name == name) return t.run(data, size);
  }
  std::abort();
}

}  // namespace cad2skill::fuzz
