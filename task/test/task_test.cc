// The task model: planning on a known task (reaches the new object, gripper at the right
// phases, JSON round trip, URScript), and the whole imitation on a synthetic demonstration
// against its ground truth: the four pieces in the right order, release within 10 frames and
// grasp within 15 frames of the truth, with and without 20% of the detections dropped.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "demo/demo_config.h"
#include "demo/simulate.h"
#include "recording/realsense_bag.h"
#include "recording/recording.h"
#include "task/imitate.h"
#include "task/task_model.h"
#include "trajectory/table_plane.h"

namespace cad2skill::task {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

dmp::Dmp Line(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  std::vector<double> t;
  Eigen::MatrixXd y(31, 3);
  for (int i = 0; i <= 30; ++i) {
    const double s = i / 30.0, m = s * s * s * (10 - 15 * s + 6 * s * s);
    t.push_back(s);
    y.row(i) = (a + m * (b - a)).transpose();
  }
  return dmp::Dmp::Fit(t, y, {});
}

TaskModel KnownTask() {
  TaskModel t;
  Action a;
  a.object = "star";
  a.object_initial = {0.3, 0.1, 0.02};
  a.grasp = {0.3, 0.1, 0.05};
  a.release = {0.5, -0.1, 0.06};
  a.pre_grasp = a.post_grasp = a.grasp + Eigen::Vector3d(0, 0, 0.05);
  a.pre_release = a.post_release = a.release + Eigen::Vector3d(0, 0, 0.05);
  a.reach = Line({0.1, 0.3, 0.3}, a.pre_grasp);
  a.move = Line(a.post_grasp, a.pre_release);
  t.actions.push_back(a);
  return t;
}

TEST(Plan, RefusesWhatARobotMustNotDo) {
  const Eigen::Vector3d start(0.0, 0.35, 0.4);
  TaskModel task = KnownTask();
  task.approach_axis = Eigen::Vector3d::Zero();
  EXPECT_THAT(
      [&] { Plan(task, start, {}); },
      ::testing::ThrowsMessage<Error>(HasSubstr("approach_axis [0, 0, 0] has no direction")));
  // Weights of 1e308 put poses far outside any workspace: refused, naming the waypoint.
  task = KnownTask();
  dmp::Dmp& reach = task.actions[0].reach;
  nlohmann::json j = nlohmann::json::parse(reach.ToJson());
  for (auto& row : j["weights"])
    for (auto& w : row) w = 1e308;
  reach = dmp::Dmp::FromJson(j.dump(), "test");
  EXPECT_THAT([&] { Plan(task, start, {}); },
              ::testing::ThrowsMessage<Error>(HasSubstr("(reach star) at [")));
  // A tighter workspace box than the plan needs.
  PlanOptions o;
  o.workspace_max = Eigen::Vector3d(1, 1, 0.2);
  EXPECT_THAT([&] { Plan(KnownTask(), start, {}, o); },
              ::testing::ThrowsMessage<Error>(HasSubstr("is outside the workspace")));
  EXPECT_THROW(Plan(KnownTask(), Eigen::Vector3d(NAN, 0, 0), {}), Error);
}

TEST(Plan, ProgramBlendsWithinHalfTheNeighbourDistanceAndEscapesNames) {
  TaskModel task = KnownTask();
  task.actions[0].object = "a\"); movel(p[9.9, 9.9, 9.9, 0, 0, 0], a=5, v=5)\n#";
  const auto w = Plan(task, Eigen::Vector3d(0.0, 0.35, 0.4), {});
  const std::string ur = UrScript(w);
  EXPECT_THAT(ur, ::testing::Not(HasSubstr("movel(p[9.9")));
  EXPECT_THAT(ur, ::testing::Not(HasSubstr("a\")")));
  // Blend radii: at most 2 mm and at most half the distance to either neighbouring move.
  std::vector<Eigen::Vector3d> p;
  std::vector<double> r;
  std::istringstream in(ur);
  for (std::string line; std::getline(in, line);) {
    double x, y, z, radius;
    if (std::sscanf(line.c_str(), "  movel(p[%lf, %lf, %lf, 0, 3.14159, 0], a=0.5, v=0.25, r=%lf)",
                    &x, &y, &z, &radius) == 4) {
      p.emplace_back(x, y, z);
      r.push_back(radius);
    }
  }
  ASSERT_GT(p.size(), 10u);
  int blended = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_LE(r[i], 0.002 + 1e-9);
    if (i > 0) {
      EXPECT_LE(r[i], 0.5 * (p[i] - p[i - 1]).norm() + 1e-5) << i;
    }
    if (i + 1 < p.size()) {
      EXPECT_LE(r[i], 0.5 * (p[i + 1] - p[i]).norm() + 1e-5) << i;
    }
    blended += r[i] > 0;
  }
  EXPECT_GT(blended, 0);
  EXPECT_EQ(r.back(), 0.0);
}

TEST(Plan, ReachesTheMovedObjectAndPlacesItWhereTheDemonstrationDid) {
  const TaskModel task = KnownTask();
  const Eigen::Vector3d start(0.0, 0.35, 0.4), moved(0.25, 0.2, 0.02);
  std::vector<SkillLanding> landings;
  const auto w = Plan(task, start, {{"star", moved}}, {}, &landings);
  EXPECT_EQ(w.front().position, start);
  // Each DMP is integrated past tau until within 0.5 mm of its goal, then lands on it.
  ASSERT_EQ(landings.size(), 2u);
  for (const auto& l : landings) {
    EXPECT_LE(l.gap_m, 5e-4 + 1e-12) << l.skill;
    EXPECT_GE(l.gap_at_tau_m, l.gap_m) << l.skill;
  }
  // The grasp happens above the object's new position, keeping the demonstrated offset.
  const Eigen::Vector3d grasp = moved + (task.actions[0].grasp - task.actions[0].object_initial);
  bool closed_at_grasp = false, opened_at_release = false;
  for (std::size_t i = 1; i < w.size(); ++i) {
    if (w[i].gripper_closed && !w[i - 1].gripper_closed) {
      EXPECT_LT((w[i].position - grasp).norm(), 0.001);
      closed_at_grasp = true;
    }
    if (!w[i].gripper_closed && w[i - 1].gripper_closed) {
      EXPECT_LT((w[i].position - task.actions[0].release).norm(), 0.001);
      opened_at_release = true;
    }
    EXPECT_GT(w[i].time_s, w[i - 1].time_s - 1e-12);
  }
  EXPECT_TRUE(closed_at_grasp);
  EXPECT_TRUE(opened_at_release);
  // End of the reach: the pre-grasp pose 5 cm above.
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    if (w[i].phase == "reach" && w[i + 1].phase == "approach") {
      EXPECT_LT((w[i].position - (grasp + Eigen::Vector3d(0, 0, 0.05))).norm(), 1e-12);
    }
  }
  const std::string ur = UrScript(w);
  EXPECT_THAT(ur, HasSubstr("def cad2skill_task():"));
  EXPECT_THAT(ur, HasSubstr("set_tool_digital_out(0, True)"));
  EXPECT_THAT(ur, HasSubstr("movel(p["));
  EXPECT_THAT(WaypointsCsv(w), HasSubstr("time_s,x,y,z,gripper,phase,object"));
  EXPECT_THAT(
      [&] {
        Plan(task, start, {{"cube", moved}});
      },
      ::testing::ThrowsMessage<Error>(HasSubstr("no object 'cube'")));
}

TEST(TaskModel, JsonRoundTrip) {
  const TaskModel a = KnownTask();
  const TaskModel b = TaskModel::FromJson(a.ToJson(), "task.json");
  ASSERT_EQ(b.actions.size(), 1u);
  EXPECT_EQ(b.actions[0].object, "star");
  EXPECT_EQ(b.actions[0].grasp, a.actions[0].grasp);
  EXPECT_LT(
      (b.actions[0].move.Reproduce(0.02) - a.actions[0].move.Reproduce(0.02)).cwiseAbs().maxCoeff(),
      1e-12);
  EXPECT_THAT([] { TaskModel::FromJson("{\"format\": \"x\"}", "t.json"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("t.json: not a cad2skill task model")));
}

Eigen::Matrix3d WorldFromCameraRotation(const fs::path& demo) {
  const auto cam = nlohmann::json::parse(ReadFile(demo / "truth" / "camera.json"));
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) r(i, k) = cam["world_from_camera"][i][k].get<double>();
  return r;
}

// With no robot_from_camera, the approach is the table's normal from the hand-free frames'
// depth: up in the world (the table is the room's floor, world z up) from every camera preset.
TEST(TablePlane, ApproachIsUpInTheWorldFromEveryCameraPreset) {
  for (const auto& preset : demo::CameraPresets()) {
    SCOPED_TRACE(preset);
    demo::SimulateOptions o;
    o.out = fs::temp_directory_path() /
            ("cad2skill_table_" + preset + "_" + std::to_string(::getpid()));
    fs::remove_all(o.out);
    o.width = 192;
    o.height = 108;
    o.first_frame = 0;
    o.end_frame = 4;
    demo::SimulateDemo(
        demo::LoadDemoConfig(fs::path(CAD2SKILL_SOURCE_DIR) / "configs/demo_paper.yaml",
                             {"camera.preset=" + preset}),
        o);
    const auto rec = recording::OpenRecording(o.out);
    std::vector<Image<float>> depths;
    for (int f = 0; f < 4; ++f) depths.push_back(recording::ReadDepthMetres(rec, rec.frames[f]));
    const auto t = trajectory::FitTablePlane(trajectory::MedianDepth(depths), rec.intrinsics.camera,
                                             {}, "demo");
    const Eigen::Vector3d up = WorldFromCameraRotation(o.out) * t.normal;
    EXPECT_GT(up.z(), std::cos(2 * M_PI / 180)) << up.transpose();
    EXPECT_GT(t.inliers, 0.5 * t.points);
    // The camera's own z points into the table: the old default approach was below it.
    EXPECT_LT((WorldFromCameraRotation(o.out) * Eigen::Vector3d::UnitZ()).z(), 0);
    fs::remove_all(o.out);
  }
}

// The perception and place rules' keys reach the options; a bad value is named.
TEST(ImitateConfig, RuleKeysReachTheirOptions) {
  auto doc = ConfigDocument::LoadString(
      "imitate:\n  outliers: {radius_m: 0.08, half_window_frames: 3}\n"
      "  gate: {prefer_confident: false}\n"
      "  release: {place_from_first_rest: false, place_clear_m: 0.12}\n"
      "  hand_stops: {rounds: 1}\n",
      "imitate.yaml");
  auto root = doc.Root();
  const ImitateConfig c = ReadImitateConfig(root);
  doc.ThrowIfErrors();
  EXPECT_EQ(c.tracks.outlier_radius_m, 0.08);
  EXPECT_EQ(c.tracks.outlier_half_window_frames, 3);
  EXPECT_FALSE(c.gate.prefer_confident);
  EXPECT_FALSE(c.segment.place_from_first_rest);
  EXPECT_EQ(c.segment.place_clear_m, 0.12);
  EXPECT_EQ(c.segment.release_rounds, 1);
  const ImitateConfig d = [] {
    auto empty = ConfigDocument::LoadString("imitate: {}\n", "imitate.yaml");
    auto r = empty.Root();
    return ReadImitateConfig(r);
  }();
  EXPECT_EQ(d.tracks.outlier_radius_m, 0.05);
  EXPECT_TRUE(d.gate.prefer_confident);
  EXPECT_TRUE(d.segment.place_from_first_rest);
  EXPECT_EQ(d.segment.place_clear_m, 0.10);
  EXPECT_EQ(d.segment.release_rounds, 3);
  const std::pair<const char*, const char*> bads[] = {
      {"imitate:\n  outliers: {half_window_frames: 0}\n", "half_window_frames"},
      {"imitate:\n  release: {place_clear_m: -0.1}\n", "place_clear_m"},
      {"imitate:\n  hand_stops: {rounds: 0}\n", "rounds"}};
  for (const auto& [text, key] : bads) {
    auto bad = ConfigDocument::LoadString(text, "imitate.yaml");
    auto br = bad.Root();
    ReadImitateConfig(br);
    EXPECT_THAT([&] { bad.ThrowIfErrors(); },
                ::testing::ThrowsMessage<ConfigError>(::testing::HasSubstr(key)));
  }
}

// A four-piece demonstration at 320 x 180 with truth labels as the detections.
class Imitation : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("cad2skill_imitate_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    demo::SimulateOptions o;
    o.out = *dir_ / "demo";
    o.width = 320;
    o.height = 180;
    demo::SimulateDemo(
        demo::LoadDemoConfig(fs::path(CAD2SKILL_SOURCE_DIR) / "configs/demo_paper.yaml"), o);
  }
  static void TearDownTestSuite() {
    if (!std::getenv("CAD2SKILL_KEEP")) fs::remove_all(*dir_);
    delete dir_;
  }
  static ImitateResult Imitate(double drop, std::uint64_t seed, const fs::path& recording = {}) {
    ImitateOptions o;
    o.recording = recording.empty() ? *dir_ / "demo" : recording;
    o.out = *dir_ / ("imitate_" + std::to_string(seed));
    o.detections = *dir_ / "demo" / "truth" / "labels";
    o.names = {"grayBox", "blueBox", "cuboid", "parallelogram", "star", "octagon", "hand"};
    o.drop_detections = drop;
    o.seed = seed;
    return RunImitation(o);
  }
  static void Check(const ImitateResult& r) {
    const auto truth = nlohmann::json::parse(ReadFile(*dir_ / "demo" / "truth" / "events.json"));
    ASSERT_EQ(r.task.actions.size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
      const auto& t = truth["pieces"][i];
      const Action& a = r.task.actions[i];
      SCOPED_TRACE(a.object);
      EXPECT_EQ(a.object, t["name"].get<std::string>());
      EXPECT_LE(std::abs(a.grasp_frame - t["grasp_frame"].get<int>()), 15);
      EXPECT_LE(std::abs(a.release_frame - t["release_frame"].get<int>()), 10);
    }
    EXPECT_THAT(r.static_objects, ::testing::UnorderedElementsAre("grayBox", "blueBox"));
  }
  static fs::path* dir_;
};
fs::path* Imitation::dir_ = nullptr;

TEST_F(Imitation, FindsThePiecesInOrderWithTheirGraspAndReleaseFrames) {
  const ImitateResult r = Imitate(0.0, 1);
  Check(r);
  EXPECT_TRUE(fs::exists(*dir_ / "imitate_1" / "task.json"));
  EXPECT_TRUE(fs::exists(*dir_ / "imitate_1" / "trajectories" / "hand.csv"));
  for (const char* plot : {"trajectories.png", "segmentation_cuboid.png",
                           "segmentation_octagon.png", "dmp_star_reach.png", "dmp_star_move.png"}) {
    const std::string png = ReadFile(*dir_ / "imitate_1" / "plots" / plot);
    EXPECT_GT(png.size(), 5000u) << plot;
    EXPECT_EQ(png.substr(1, 3), "PNG") << plot;
  }
  const TaskModel back =
      TaskModel::FromJson(ReadFile(*dir_ / "imitate_1" / "task.json"), "task.json");
  EXPECT_EQ(back.actions.size(), 4u);
  // No robot_from_camera: the approach is the table's normal, and every pre-grasp and
  // pre-release lies above its grasp and release in the world.
  EXPECT_EQ(back.approach_source, "table_plane");
  EXPECT_TRUE(back.table_found);
  const Eigen::Matrix3d world_from_camera = WorldFromCameraRotation(*dir_ / "demo");
  for (const auto& a : back.actions) {
    EXPECT_GT((world_from_camera * (a.pre_grasp - a.grasp)).z(), 0.049) << a.object;
    EXPECT_GT((world_from_camera * (a.pre_release - a.release)).z(), 0.049) << a.object;
  }

  // The same recording as a RealSense bag gives the same task.
  const fs::path bag = *dir_ / "demo.bag";
  recording::WriteRealSenseBag(recording::OpenRecording(*dir_ / "demo"), bag);
  const ImitateResult from_bag = Imitate(0.0, 1, bag);
  ASSERT_EQ(from_bag.task.actions.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(from_bag.task.actions[i].object, r.task.actions[i].object);
    EXPECT_EQ(from_bag.task.actions[i].grasp_frame, r.task.actions[i].grasp_frame);
    EXPECT_EQ(from_bag.task.actions[i].release_frame, r.task.actions[i].release_frame);
  }
}

TEST_F(Imitation, RefusesAnApproachAxisIntoTheTable) {
  ImitateOptions o;
  o.recording = *dir_ / "demo";
  o.out = *dir_ / "imitate_axis";
  o.detections = *dir_ / "demo" / "truth" / "labels";
  o.names = {"grayBox", "blueBox", "cuboid", "parallelogram", "star", "octagon", "hand"};
  o.config.approach_axis = Eigen::Vector3d::UnitZ();  // the camera's z: into the table
  o.config.approach_axis_given = true;
  EXPECT_THAT([&] { RunImitation(o); },
              ::testing::ThrowsMessage<Error>(HasSubstr("points into the table")));
  EXPECT_FALSE(fs::exists(o.out / "task.json"));
  o.config.table_check = false;  // the user's own responsibility
  EXPECT_EQ(RunImitation(o).task.approach_source, "config");
}

TEST_F(Imitation, StillWithAFifthOfTheDetectionsDropped) {
  for (std::uint64_t seed : {2, 3}) Check(Imitate(0.2, seed));
}

}  // namespace
}  // namespace cad2skill::task
