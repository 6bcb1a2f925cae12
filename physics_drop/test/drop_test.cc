#include "physics_drop/drop.h"

#include <cmath>

#include <gtest/gtest.h>

#include "assets/builtin_objects.h"
#include "assets/primitives.h"

namespace cad2skill::physics_drop {
namespace {

scene::LoadedObject FromMesh(const std::string& name, Mesh mesh) {
  scene::LoadedObject o;
  o.spec.name = name;
  o.mesh = std::move(mesh);
  o.report.boundary_edges = CountBoundaryEdges(WeldVertices(o.mesh, 1e-9));
  return o;
}

Mesh InMetres(Mesh m, bool recenter = true) {
  for (auto& p : m.positions) p *= 0.001f;
  if (recenter) {
    const Eigen::Vector3f c = Bounds(m).Center().cast<float>();
    for (auto& p : m.positions) p -= c;
  }
  return m;
}

std::vector<scene::LoadedObject> PaperObjects() {
  std::vector<scene::LoadedObject> out;
  for (const auto& b : assets::BuiltinObjects())
    out.push_back(FromMesh(b.name, InMetres(b.mesh_mm)));
  return out;
}

TEST(Drop, BoxRestsOnTheFloorAtHalfItsHeight) {
  const Eigen::Vector3d size(0.10, 0.06, 0.04);
  std::vector<scene::LoadedObject> objects = {FromMesh("box", assets::MakeBox(size))};
  DropConfig cfg;
  const Dropper dropper(objects, scene::RoomSpec{}, cfg);
  for (std::uint64_t seed : {1, 2, 3}) {
    Rng rng(seed);
    const DropResult r = dropper.Drop({0}, rng);
    ASSERT_EQ(r.instances.size(), 1u);
    EXPECT_TRUE(r.diagnostics.all_at_rest);
    const Pose& pose = r.instances[0].world_from_object;
    // Height of the box's lowest point below its centre, for its settled orientation.
    const Eigen::Matrix3d R = pose.linear();
    double half_height = 0;
    for (int k = 0; k < 3; ++k) half_height += 0.5 * std::abs(R(2, k)) * size[k];
    // It rests on a face: its height is one of the box's sizes.
    const double off_face =
        std::min({std::abs(2 * half_height - size[0]), std::abs(2 * half_height - size[1]),
                  std::abs(2 * half_height - size[2])});
    EXPECT_LT(off_face, 1e-3) << "seed " << seed;
    EXPECT_NEAR(pose.translation().z(), half_height, 1e-3) << "seed " << seed;
  }
}

TEST(Drop, TwentyFiveInstancesOfTheSixObjectsSettleInsideTheRoom) {
  const auto objects = PaperObjects();
  const Dropper dropper(objects, scene::RoomSpec{}, DropConfig{});
  // The two boxes, then the pieces, 25 instances in all.
  std::vector<int> instances = {0, 1};
  for (int i = 0; i < 23; ++i) instances.push_back(2 + i % 4);
  Rng rng(11);
  const DropResult r = dropper.Drop(instances, rng);
  EXPECT_EQ(r.instances.size(), 25u);
  EXPECT_EQ(r.diagnostics.not_placed, 0);
  EXPECT_TRUE(r.diagnostics.all_at_rest);
  EXPECT_TRUE(r.diagnostics.left_room.empty());
  EXPECT_LT(r.diagnostics.max_penetration_m, 0.002);
  EXPECT_LE(r.diagnostics.simulated_time_s, DropConfig{}.max_time_s);
  for (const auto& inst : r.instances) {
    EXPECT_TRUE(inst.at_rest);
    EXPECT_GT(inst.world_from_object.translation().z(), 0.0);
    EXPECT_LT(inst.world_from_object.translation().head<2>().norm(), 2.0);
  }
}

// Continues a settled scene for `seconds` at 480 Hz with no early stop and no sleep hint: the
// largest distance any instance then moves.
double LargestMoveAfter(const std::vector<scene::LoadedObject>& objects, const DropResult& r,
                        double seconds) {
  DropConfig reference;
  reference.step_hz = 480;
  reference.sleep_at_rest = false;
  reference.min_time_s = reference.max_time_s = seconds;
  const Dropper later(objects, scene::RoomSpec{}, reference);
  const DropResult l = later.Settle(r.instances);
  double moved = 0;
  for (std::size_t i = 0; i < r.instances.size(); ++i) {
    moved = std::max(moved, (l.instances[i].world_from_object.translation() -
                             r.instances[i].world_from_object.translation())
                                .norm());
  }
  return moved;
}

TEST(Drop, ASceneEndsWhenItIsAtRestAndThePosesStayPut) {
  const auto objects = PaperObjects();
  const DropConfig cfg;
  const Dropper dropper(objects, scene::RoomSpec{}, cfg);
  std::vector<int> instances = {0, 1};
  for (int i = 0; i < 23; ++i) instances.push_back(2 + i % 4);
  for (std::uint64_t seed : {11, 12, 13}) {
    Rng rng(seed);
    const DropResult r = dropper.Drop(instances, rng);
    EXPECT_TRUE(r.diagnostics.all_at_rest) << "seed " << seed;
    // Falling from up to 0.6 m and tumbling takes about a second; far from max_time_s.
    EXPECT_LT(r.diagnostics.simulated_time_s, 4.0) << "seed " << seed;
    EXPECT_GE(r.diagnostics.simulated_time_s, cfg.min_time_s);
    // Resting, not frozen mid-fall: another second of simulation moves nothing by 5 mm.
    const double moved = LargestMoveAfter(objects, r, 1.0);
    EXPECT_LT(moved, 0.005) << "seed " << seed;
  }
}

TEST(Drop, RestIsJudgedOverAWholeWindow) {
  // A box released 30 cm up with no minimum time, sampled every step: in its first step it
  // moves far less than rest_position_m, so a test that did not wait for a full window of
  // samples would stop it in the air.
  const Eigen::Vector3d size(0.10, 0.06, 0.04);
  std::vector<scene::LoadedObject> objects = {FromMesh("box", assets::MakeBox(size))};
  DropConfig cfg;
  cfg.min_time_s = 0;
  cfg.rest_samples = static_cast<int>(cfg.rest_window_s * cfg.step_hz);
  const Dropper dropper(objects, scene::RoomSpec{}, cfg);
  scene::PlacedInstance box;
  box.object = 0;
  box.world_from_object.translation() = Eigen::Vector3d(0, 0, 0.3);
  const DropResult r = dropper.Settle({box});
  EXPECT_TRUE(r.diagnostics.all_at_rest);
  EXPECT_NEAR(r.instances[0].world_from_object.translation().z(), 0.02, 1e-3);
  EXPECT_GE(r.diagnostics.simulated_time_s, 0.25 + cfg.rest_window_s);

  // One sample a window compares the window's ends: the scene ends on a window boundary.
  cfg.rest_window_s = 1;
  cfg.rest_samples = 1;
  cfg.sleep_at_rest = false;
  const DropResult ends = Dropper(objects, scene::RoomSpec{}, cfg).Settle({box});
  EXPECT_TRUE(ends.diagnostics.all_at_rest);
  EXPECT_DOUBLE_EQ(ends.diagnostics.simulated_time_s,
                   std::round(ends.diagnostics.simulated_time_s));
  EXPECT_NEAR(ends.instances[0].world_from_object.translation().z(), 0.02, 1e-3);
}

TEST(Drop, RestSettingsAreChecked) {
  auto issues = [](const std::string& yaml) -> std::string {
    try {
      auto doc = ConfigDocument::LoadString(yaml, "d.yaml");
      auto root = doc.Root();
      ReadDropConfig(root);
      doc.ThrowIfErrors();
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(issues("drop: {rest_window_s: 0.5, rest_samples: 4, sleep_at_rest: false}\n"), "");
  EXPECT_NE(issues("drop: {rest_samples: 0}\n").find("drop.rest_samples"), std::string::npos);
  EXPECT_NE(issues("drop: {rest_window_s: 0}\n").find("drop.rest_window_s"), std::string::npos);
  EXPECT_NE(issues("drop: {sleep_at_rest: maybe}\n").find("drop.sleep_at_rest"), std::string::npos);
  EXPECT_NE(issues("drop: {check_interval_s: 1}\n").find("unknown key"), std::string::npos);
}

TEST(Drop, OpenBoxIsDecomposedAndACuboidDroppedOverItEndsInside) {
  const auto objects = PaperObjects();
  const Dropper dropper(objects, scene::RoomSpec{}, DropConfig{});
  EXPECT_TRUE(dropper.collision_info(1).decomposed);
  EXPECT_GE(dropper.collision_info(1).parts, 5);  // floor and four walls at least
  EXPECT_FALSE(dropper.collision_info(2).decomposed);
  EXPECT_LE(dropper.collision_info(4).vertices, DropConfig{}.max_hull_vertices);

  // Blue box upright on the floor; the cuboid released 20 cm above its centre, tilted.
  scene::PlacedInstance box;
  box.object = 1;
  box.world_from_object.translation() = Eigen::Vector3d(0.3, -0.2, 0.04);
  scene::PlacedInstance cuboid;
  cuboid.object = 2;
  cuboid.world_from_object.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  cuboid.world_from_object.translation() = Eigen::Vector3d(0.3, -0.2, 0.25);
  const DropResult r = dropper.Settle({box, cuboid});
  ASSERT_EQ(r.instances.size(), 2u);
  EXPECT_TRUE(r.diagnostics.all_at_rest);
  const Pose box_from_cuboid =
      r.instances[0].world_from_object.inverse() * r.instances[1].world_from_object;
  const Eigen::Vector3d p = box_from_cuboid.translation();
  // Inside the cavity: within the inner walls (96 x 71 mm half sizes) and below the rim.
  EXPECT_LT(std::abs(p.x()), 0.096);
  EXPECT_LT(std::abs(p.y()), 0.071);
  EXPECT_LT(p.z(), 0.04);
  EXPECT_GT(p.z(), -0.04 + 0.004);  // above the inner floor
  // The box stayed where it was.
  EXPECT_NEAR(r.instances[0].world_from_object.translation().z(), 0.04, 0.002);
}

TEST(Drop, SameSeedGivesBitIdenticalPoses) {
  const auto objects = PaperObjects();
  const Dropper dropper(objects, scene::RoomSpec{}, DropConfig{});
  const std::vector<int> instances = {0, 1, 2, 3, 4, 5, 2, 3, 4, 5};
  Rng a(5), b(5), c(6);
  const DropResult ra = dropper.Drop(instances, a);
  const DropResult rb = dropper.Drop(instances, b);
  const DropResult rc = dropper.Drop(instances, c);
  ASSERT_EQ(ra.instances.size(), rb.instances.size());
  bool any_different = false;
  for (std::size_t i = 0; i < ra.instances.size(); ++i) {
    EXPECT_EQ(ToRowMajor(ra.instances[i].world_from_object),
              ToRowMajor(rb.instances[i].world_from_object));
    any_different |= ToRowMajor(ra.instances[i].world_from_object) !=
                     ToRowMajor(rc.instances[i].world_from_object);
  }
  EXPECT_TRUE(any_different);
  EXPECT_EQ(ra.diagnostics.simulated_time_s, rb.diagnostics.simulated_time_s);
}

TEST(Drop, InstanceCountsComeFromTheDistributions) {
  std::vector<scene::ObjectSpec> specs(2);
  specs[0].instances = Distribution::Constant(1);
  specs[1].instances = Distribution::Integers(4, 6);
  Rng rng(3);
  for (int i = 0; i < 50; ++i) {
    const auto inst = SampleInstances(specs, rng);
    ASSERT_GE(inst.size(), 5u);
    ASSERT_LE(inst.size(), 7u);
    EXPECT_EQ(inst[0], 0);
    EXPECT_EQ(std::count(inst.begin(), inst.end(), 1), static_cast<long>(inst.size() - 1));
  }
}

TEST(Drop, FlatMeshIsRejected) {
  Mesh flat;
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  flat.triangles = {{0, 1, 2}};
  std::vector<scene::LoadedObject> objects = {FromMesh("sheet", flat)};
  EXPECT_THROW(Dropper(objects, scene::RoomSpec{}, DropConfig{}), Error);
}

}  // namespace
}  // namespace cad2skill::physics_drop
