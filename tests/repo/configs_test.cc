// Every file in configs/ loads strictly and its objects' meshes load.
#include <filesystem>

#include <gtest/gtest.h>

#include "dataset/project_config.h"
#include "demo/demo_config.h"
#include "pipeline/pipeline.h"

namespace cad2skill {
namespace {

TEST(Configs, EveryConfigLoads) {
  const std::filesystem::path dir = std::filesystem::path(CAD2SKILL_SOURCE_DIR) / "configs";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    ++n;
    try {
      // pipeline_*.yaml are `pipeline` configs (their objects and demo configs load too);
      // demo_*.yaml are `simulate-demo` configs; the rest dataset (project) configs.
      if (entry.path().filename().string().rfind("pipeline_", 0) == 0) {
        const auto p = pipeline::LoadPipelineConfig(entry.path());
        EXPECT_FALSE(dataset::LoadProjectConfig(p.objects).scene.objects.empty());
        EXPECT_FALSE(demo::LoadDemoConfig(p.demo.config, p.demo.set).scene.objects.empty());
        continue;
      }
      const scene::SceneSpec spec = entry.path().filename().string().rfind("demo_", 0) == 0
                                        ? demo::LoadDemoConfig(entry.path()).scene
                                        : dataset::LoadProjectConfig(entry.path()).scene;
      EXPECT_FALSE(spec.objects.empty());
      const auto objects = scene::LoadObjects(spec);
      EXPECT_EQ(objects.size(), spec.objects.size());
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
  }
  EXPECT_GE(n, 1);
}

TEST(Configs, PaperConfigNamesTheSixClassesInOrder) {
  const auto config = dataset::LoadProjectConfig(std::filesystem::path(CAD2SKILL_SOURCE_DIR) /
                                                 "configs/paper.yaml");
  const std::vector<std::string> expected = {"grayBox",       "blueBox", "cuboid",
                                             "parallelogram", "star",    "octagon"};
  ASSERT_EQ(config.scene.objects.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(config.scene.objects[i].name, expected[i]);
    EXPECT_EQ(config.scene.objects[i].load.unit, assets::Unit::kMillimetre);
  }
}

}  // namespace
}  // namespace cad2skill
