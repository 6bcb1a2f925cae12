#include "assets/builtin_objects.h"

#include <gtest/gtest.h>

#include "assets/mesh_loader.h"

namespace cad2skill::assets {
namespace {

TEST(BuiltinObjects, CommittedFilesMatchTheirDimensions) {
  const std::filesystem::path dir = std::filesystem::path(CAD2SKILL_SOURCE_DIR) / "assets/objects";
  const auto objects = BuiltinObjects();
  ASSERT_EQ(objects.size(), 6u);
  const std::vector<std::string> names = {"grayBox",       "blueBox", "cuboid",
                                          "parallelogram", "star",    "octagon"};
  for (std::size_t i = 0; i < objects.size(); ++i) {
    SCOPED_TRACE(objects[i].name);
    EXPECT_EQ(objects[i].name, names[i]);
    LoadReport report;
    const Mesh loaded = LoadMesh(dir / objects[i].file, {}, &report);
    EXPECT_EQ(report.boundary_edges, 0u) << "built-in meshes are closed";
    const double expected_volume = SignedVolume(objects[i].mesh_mm) * 1e-9;
    EXPECT_GT(expected_volume, 0);
    EXPECT_NEAR(SignedVolume(loaded), expected_volume, expected_volume * 1e-5);
    const AxisBox a = Bounds(loaded), b = Bounds(objects[i].mesh_mm);
    EXPECT_TRUE(a.Size().isApprox(b.Size() * 1e-3, 1e-5));
  }
  // The containers: about 20 x 15 x 8 cm, open on top (volume far below the hull's).
  const AxisBox box = Bounds(objects[1].mesh_mm);
  EXPECT_NEAR(box.Size().x(), 200, 1e-9);
  EXPECT_NEAR(box.Size().y(), 150, 1e-9);
  EXPECT_NEAR(box.Size().z(), 80, 1e-9);
  const double walls = 200.0 * 150 * 80 - 192.0 * 142 * 76;
  EXPECT_NEAR(SignedVolume(objects[1].mesh_mm), walls, 1e-3);
}

}  // namespace
}  // namespace cad2skill::assets
