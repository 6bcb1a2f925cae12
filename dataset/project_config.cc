#include "dataset/project_config.h"

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/io.h"
#include "core/version.h"

namespace cad2skill::dataset {
namespace {

ProjectConfig Read(ConfigDocument doc) {
  ProjectConfig c;
  ConfigNode root = doc.Root();
  root.Read("seed", &c.seed);
  c.scene = scene::ReadSceneSpec(root, /*check_mesh_files=*/true);
  c.drop = physics_drop::ReadDropConfig(root);
  c.render = render::ReadRenderSetup(root);
  c.dataset = train_export::ReadLabelConfig(root);
  root.Finish();
  doc.ThrowIfErrors();
  c.source = doc.name();
  c.resolved_yaml = doc.ResolvedYaml();
  c.hash = HashHex(c.resolved_yaml);
  return c;
}

}  // namespace

ProjectConfig LoadProjectConfig(const std::filesystem::path& file,
                                const std::vector<std::string>& overrides) {
  return Read(ConfigDocument::LoadFile(file, overrides));
}

ProjectConfig LoadProjectConfigString(const std::string& text, const std::string& name,
                                      const std::vector<std::string>& overrides) {
  return Read(ConfigDocument::LoadString(text, name, overrides));
}

void WriteRunRecord(const ProjectConfig& config, const std::filesystem::path& out_dir,
                    const std::string& command) {
  WriteFileAtomic(out_dir / "config.resolved.yaml", config.resolved_yaml);
  nlohmann::ordered_json manifest;
  manifest["tool"] = "cad2skill";
  manifest["version"] = kVersion;
  manifest["command"] = command;
  manifest["config"] = config.source;
  manifest["seed"] = config.seed;
  manifest["config_hash"] = config.hash;
  WriteFileAtomic(out_dir / "manifest.json", manifest.dump(2) + "\n");
}

}  // namespace cad2skill::dataset
