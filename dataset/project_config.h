// The whole configuration of a run: one YAML file, every section read strictly.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "physics_drop/drop.h"
#include "render/render_config.h"
#include "scene/scene_config.h"
#include "train_export/yolo_dataset.h"

namespace cad2skill::dataset {

struct ProjectConfig {
  std::uint64_t seed = 0;
  scene::SceneSpec scene;
  physics_drop::DropConfig drop;
  render::RenderSetup render;  // render:, lights:, materials:, camera:
  train_export::LabelConfig dataset;

  std::string source;         // the file it came from
  std::string resolved_yaml;  // every value as used, defaults included
  std::string hash;           // hash of resolved_yaml
};

// Loads and checks a config; throws ConfigError listing every violation.
ProjectConfig LoadProjectConfig(const std::filesystem::path& file,
                                const std::vector<std::string>& overrides = {});
ProjectConfig LoadProjectConfigString(const std::string& text, const std::string& name,
                                      const std::vector<std::string>& overrides = {});

// Writes `config.resolved.yaml` and `manifest.json` (tool, version, command, seed, config hash)
// into `out_dir`.
void WriteRunRecord(const ProjectConfig& config, const std::filesystem::path& out_dir,
                    const std::string& command);

}  // namespace cad2skill::dataset
