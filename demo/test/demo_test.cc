// The synthetic demonstration: the timeline's physics and events, the depth sensor model, and a
// small rendered demonstration checked against its own ground truth (masks move only while a
// piece is carried or settling, depth of static objects equals a ray cast of their poses, the
// recording reads back, the same seed gives the same bytes however the frames are split).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "demo/demo_config.h"
#include "demo/sensor.h"
#include "demo/simulate.h"
#include "demo/timeline.h"
#include "physics_drop/drop.h"
#include "recording/recording.h"
#include "render/image_io.h"

namespace cad2skill::demo {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kConfig = fs::path(CAD2SKILL_SOURCE_DIR) / "configs" / "demo_paper.yaml";

fs::path TempDir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("cad2skill_demo_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  return d;
}

// ---------------------------------------------------------------------------------------------
// Timeline

struct Built {
  DemoConfig config;
  std::vector<scene::LoadedObject> objects;
  std::unique_ptr<physics_drop::Dropper> physics;
  Timeline tl;
};

Built Build(const std::vector<std::string>& overrides = {}) {
  Built b;
  b.config = LoadDemoConfig(kConfig, overrides);
  b.objects = scene::LoadObjects(b.config.scene);
  b.physics =
      std::make_unique<physics_drop::Dropper>(b.objects, b.config.scene.room, b.config.physics);
  b.tl = BuildTimeline(b.config, b.objects, *b.physics);
  return b;
}

TEST(Timeline, PiecesGoFromTheSourceBoxToTheTargetBoxInOrder) {
  const Built b = Build();
  const Timeline& tl = b.tl;
  ASSERT_EQ(tl.pieces.size(), 4u);
  const BoxInterior tgt = FindBoxInterior(b.objects[0].mesh, "grayBox");
  const int lead = static_cast<int>(std::lround(b.config.task.lead_in_s * tl.fps));
  for (int f = 0; f < lead; ++f) EXPECT_FALSE(tl.hand_present[static_cast<std::size_t>(f)]) << f;
  for (int f = tl.frames - lead; f < tl.frames; ++f)
    EXPECT_FALSE(tl.hand_present[static_cast<std::size_t>(f)]) << f;
  int previous_release = 0;
  for (const auto& p : tl.pieces) {
    SCOPED_TRACE(p.name);
    EXPECT_GT(p.grasp_frame, previous_release);
    EXPECT_LT(p.grasp_frame, p.release_frame);
    EXPECT_GE(p.settled_frame, p.release_frame);
    EXPECT_LE(p.settled_frame - p.release_frame, 10);  // released 1 mm above its rest
    previous_release = p.release_frame;
    const auto k = static_cast<std::size_t>(p.instance);
    // Static before the grasp, static after settling.
    const Pose start = tl.world_from_instance[0][k];
    for (int f = 0; f < p.grasp_frame; ++f)
      ASSERT_TRUE(tl.world_from_instance[static_cast<std::size_t>(f)][k].isApprox(start)) << f;
    const Pose end = tl.world_from_instance.back()[k];
    for (int f = p.settled_frame; f < tl.frames; ++f)
      ASSERT_TRUE(tl.world_from_instance[static_cast<std::size_t>(f)][k].isApprox(end)) << f;
    // Carried: a fixed pose relative to the palm, the piece's top under the fingertips.
    const auto g = static_cast<std::size_t>(p.grasp_frame);
    const Pose hand_from_piece = tl.world_from_hand[g].inverse() * tl.world_from_instance[g][k];
    const AxisBox piece_bounds = Bounds(b.objects[static_cast<std::size_t>(p.object)].mesh);
    EXPECT_LT(
        (hand_from_piece.translation() - Eigen::Vector3d(0.072, 0, -0.015 - piece_bounds.max.z()))
            .norm(),
        1e-6);
    for (int f = p.grasp_frame; f < p.release_frame; ++f) {
      const auto fi = static_cast<std::size_t>(f);
      ASSERT_TRUE(tl.hand_present[fi]);
      ASSERT_TRUE((tl.world_from_hand[fi].inverse() * tl.world_from_instance[fi][k])
                      .isApprox(hand_from_piece, 1e-9));
    }
    // Ends inside the gray box, resting on its floor, upright.
    const Pose box_from_piece = tl.world_from_instance.back()[1].inverse() * end;
    const Eigen::Vector3d c = box_from_piece.translation();
    EXPECT_GT(c.x(), tgt.inner_min.x());
    EXPECT_LT(c.x(), tgt.inner_max.x());
    EXPECT_GT(c.y(), tgt.inner_min.y());
    EXPECT_LT(c.y(), tgt.inner_max.y());
    EXPECT_GT(box_from_piece.linear()(2, 2), 0.999);
    const AxisBox bounds = Bounds(b.objects[static_cast<std::size_t>(p.object)].mesh);
    EXPECT_NEAR(c.z() + bounds.min.z(), tgt.floor_z, 0.003);
  }
  // Built-in boxes: 200 x 150 x 80 mm outside, 4 mm walls and floor.
  EXPECT_NEAR(tgt.floor_z, 0.004, 1e-6);
  EXPECT_NEAR(tgt.inner_max.x() - tgt.inner_min.x(), 0.192, 1e-6);
  EXPECT_NEAR(tgt.inner_max.y() - tgt.inner_min.y(), 0.142, 1e-6);
}

TEST(Timeline, TheSeedChangesTimingAndLayoutAndNothingElseDoes) {
  const Built a = Build(), b = Build(), c = Build({"seed=7"});
  EXPECT_EQ(a.tl.frames, b.tl.frames);
  for (std::size_t i = 0; i < a.tl.pieces.size(); ++i)
    EXPECT_EQ(a.tl.pieces[i].grasp_frame, b.tl.pieces[i].grasp_frame);
  EXPECT_NE(a.tl.pieces[1].grasp_frame, c.tl.pieces[1].grasp_frame);
}

TEST(Timeline, BadTasksAreRejectedWithTheReason) {
  const auto error_of = [](const std::vector<std::string>& overrides) {
    try {
      Build(overrides);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(error_of({"task.clearance_m=0.03"}),
              HasSubstr("box 'blueBox' (inside 0.192 x 0.142 m) cannot hold the 4 pieces"));
  EXPECT_THAT(error_of({"camera.preset=custom", "camera.position=[2.0, 0, 0.3]",
                        "camera.look_at=[3.0, 0, 0.3]"}),
              HasSubstr("does not see box"));
  EXPECT_THAT(error_of({"camera.preset=custom", "camera.position=[0.0, 0.3, 0.25]",
                        "camera.look_at=[0.16, 0, 0.04]"}),
              HasSubstr("does not see box 'blueBox'"));
  EXPECT_THAT(error_of({"task.pieces=[cuboid, cuboid]"}), HasSubstr("listed twice"));
  EXPECT_THAT(error_of({"task.pieces=[cuboid, grayBox]"}), HasSubstr("is a box, not a piece"));
  EXPECT_THAT(error_of({"task.pieces=[cuboid, sphere]"}), HasSubstr("sphere"));
  EXPECT_THAT(error_of({"camera.preset=top"}), HasSubstr("camera.preset"));
}

// ---------------------------------------------------------------------------------------------
// Sensor

SensorConfig AllOff() {
  SensorConfig c;
  c.noise = c.edges = c.dark = c.specular = c.motion = false;
  return c;
}

TEST(Sensor, AllEffectsOffGivesTheQuantisedDepth) {
  Image<float> depth(64, 48, 1, 0.8123f);
  depth.at(3, 3) = 0;
  depth.at(4, 4) = 9.f;  // beyond max_range_m
  Rng rng(1);
  const auto out = SimulateDepth(AllOff(), {&depth, nullptr, nullptr, nullptr}, rng);
  EXPECT_EQ(out.at(10, 10), 812);
  EXPECT_EQ(out.at(3, 3), 0);
  EXPECT_EQ(out.at(4, 4), 0);
}

TEST(Sensor, InputsOfAnotherSizeThanTheDepthAreRefused) {
  Image<float> depth(64, 48, 1, 1.f), small(32, 48, 1, 0.f);
  Rng rng(1);
  const std::pair<SensorInputs, const char*> cases[] = {
      {{&depth, &small, nullptr, nullptr}, "albedo luminance of 32 x 48 for depth of 64 x 48"},
      {{&depth, nullptr, &small, nullptr}, "specular of 32 x 48"},
      {{&depth, nullptr, nullptr, &small}, "angular speed of 32 x 48"}};
  for (const auto& [in, message] : cases) {
    try {
      SimulateDepth(AllOff(), in, rng);
      ADD_FAILURE() << "no error for " << message;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(message));
    }
  }
}

TEST(Sensor, NoiseGrowsWithDistanceAsConfigured) {
  SensorConfig c = AllOff();
  c.noise = true;
  c.depth_scale = 0.0001;
  for (const float z : {0.5f, 2.0f}) {
    Image<float> depth(200, 200, 1, z);
    Rng rng(3);
    const auto out = SimulateDepth(c, {&depth, nullptr, nullptr, nullptr}, rng);
    double sum = 0, sum2 = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double e = out.data()[i] * c.depth_scale - z;
      sum += e;
      sum2 += e * e;
    }
    const double n = static_cast<double>(out.size());
    const double sigma = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    const double expected = c.noise_sigma_m + c.noise_sigma_per_m2 * z * z;
    EXPECT_NEAR(sigma, expected, 0.05 * expected) << z;
    EXPECT_NEAR(sum / n, 0, 0.05 * expected);
  }
}

// With certain loss, the readings lost are exactly the pixels within the radius (a square) of
// a pixel next to a depth step: here the four neighbours of a hole and of a raised pixel at the
// image's corner (the border itself is no step).
TEST(Sensor, EdgesAreTheSquareAroundEveryStepPixel) {
  for (const int r : {1, 2, 5}) {
    Image<float> depth(64, 48, 1, 1.0f);
    depth.at(30, 20) = 0;   // a hole
    depth.at(0, 0) = 1.1f;  // a step at the corner
    SensorConfig c = AllOff();
    c.edges = true;
    c.edge_probability = 1;
    c.edge_radius_px = r * 1280 / 64;
    Rng rng(2);
    const auto out = SimulateDepth(c, {&depth, nullptr, nullptr, nullptr}, rng);
    const std::vector<std::pair<int, int>> steps = {{29, 20}, {31, 20}, {30, 19}, {30, 21},
                                                    {0, 0},   {1, 0},   {0, 1}};
    int wrong = 0;
    for (int y = 0; y < 48; ++y) {
      for (int x = 0; x < 64; ++x) {
        bool near = false;
        for (const auto& [sx, sy] : steps)
          near = near || (std::abs(x - sx) <= r && std::abs(y - sy) <= r);
        const bool lost = out.at(x, y) == 0;
        wrong += lost != (near || (x == 30 && y == 20));
      }
    }
    EXPECT_EQ(wrong, 0) << "radius " << r;
  }
}

TEST(Sensor, EdgesDarkSpecularAndMotionLoseReadings) {
  Image<float> depth(128, 64, 1, 1.0f);
  for (int y = 0; y < 64; ++y)
    for (int x = 64; x < 128; ++x) depth.at(x, y) = 1.2f;  // a 20 cm step at x = 64
  Image<float> zero(128, 64, 1, 0.f), bright(128, 64, 1, 0.5f);
  const auto valid_fraction = [&](const SensorConfig& c, const SensorInputs& in, int x0, int x1) {
    Rng rng(5);
    const auto out = SimulateDepth(c, in, rng);
    int valid = 0, n = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = x0; x < x1; ++x, ++n) valid += out.at(x, y) > 0;
    return static_cast<double>(valid) / n;
  };
  SensorConfig edges = AllOff();
  edges.edges = true;
  edges.edge_radius_px = 20;  // 2 px at this width
  EXPECT_NEAR(valid_fraction(edges, {&depth, &bright, &zero, &zero}, 62, 66), 0.2, 0.08);
  EXPECT_EQ(valid_fraction(edges, {&depth, &bright, &zero, &zero}, 0, 40), 1.0);
  SensorConfig dark = AllOff();
  dark.dark = true;
  Image<float> black(128, 64, 1, 0.01f);
  EXPECT_NEAR(valid_fraction(dark, {&depth, &black, &zero, &zero}, 0, 128), 0.1, 0.03);
  EXPECT_EQ(valid_fraction(dark, {&depth, &bright, &zero, &zero}, 0, 128), 1.0);
  SensorConfig spec = AllOff();
  spec.specular = true;
  Image<float> glint(128, 64, 1, 2.f);
  EXPECT_NEAR(valid_fraction(spec, {&depth, &bright, &glint, &zero}, 0, 128), 0.1, 0.03);
  SensorConfig motion = AllOff();
  motion.motion = true;
  Image<float> fast(128, 64, 1, 1.f);
  Image<float> half(
      128, 64, 1, static_cast<float>(0.5 * (motion.motion_start_radps + motion.motion_full_radps)));
  EXPECT_EQ(valid_fraction(motion, {&depth, &bright, &zero, &fast}, 0, 128), 0.0);
  EXPECT_NEAR(valid_fraction(motion, {&depth, &bright, &zero, &half}, 0, 128), 0.5, 0.03);
}

// ---------------------------------------------------------------------------------------------
// A rendered demonstration: two pieces, 320 x 180.

const std::vector<std::string> kSmall = {"task.pieces=[cuboid, star]"};

class RenderedDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(TempDir("rendered"));
    SimulateOptions o;
    o.out = *dir_;
    o.width = 320;
    o.height = 180;
    summary_ = new SimulateSummary(SimulateDemo(LoadDemoConfig(kConfig, kSmall), o));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete summary_;
  }
  static nlohmann::json Events() {
    return nlohmann::json::parse(ReadFile(*dir_ / "truth" / "events.json"));
  }
  static Image<std::uint16_t> Ids(int f) {
    return render::ReadU16(*dir_ / "truth" / "instance" / (recording::FrameName(f) + ".png"));
  }
  static fs::path* dir_;
  static SimulateSummary* summary_;
};
fs::path* RenderedDemo::dir_ = nullptr;
SimulateSummary* RenderedDemo::summary_ = nullptr;

TEST_F(RenderedDemo, MasksMoveOnlyWhileAPieceIsCarriedOrSettling) {
  const auto events = Events();
  const int frames = events["frames"];
  ASSERT_EQ(summary_->written, frames);
  struct Window {
    int id, grasp, release, settled;
  };
  std::vector<Window> pieces;
  for (const auto& p : events["pieces"])
    pieces.push_back(
        {p["instance"].get<int>() + 1, p["grasp_frame"], p["release_frame"], p["settled_frame"]});
  const int hand_id = 5;  // two boxes, two pieces, then the hand
  const Image<std::uint16_t> first = Ids(0);
  Image<std::uint16_t> prev = first;
  for (int f = 1; f < frames; ++f) {
    const Image<std::uint16_t> now = Ids(f);
    const auto moving = [&](int id) {
      if (id == hand_id) return true;
      for (const auto& w : pieces)
        if (w.id == id && f >= w.grasp && f <= w.settled) return true;
      return false;
    };
    for (std::size_t k = 0; k < pieces.size(); ++k) {
      const Window& w = pieces[k];
      int unexplained = 0;
      for (std::size_t i = 0; i < now.size(); ++i) {
        const bool a = prev.data()[i] == w.id, b = now.data()[i] == w.id;
        if (a == b) continue;
        // Outside its window a piece's mask may change only where something moving covers or
        // uncovers it.
        if (!moving(w.id) && !moving(prev.data()[i]) && !moving(now.data()[i])) ++unexplained;
      }
      ASSERT_EQ(unexplained, 0) << "piece " << w.id << " frame " << f;
    }
    prev = now;
  }
  // And each piece did move: from one box to the other, its first and last masks are apart.
  for (const Window& w : pieces) {
    int before = 0, after = 0, both = 0;
    for (std::size_t i = 0; i < prev.size(); ++i) {
      before += first.data()[i] == w.id;
      after += prev.data()[i] == w.id;
      both += first.data()[i] == w.id && prev.data()[i] == w.id;
    }
    EXPECT_GT(before, 20);
    EXPECT_GT(after, 20);
    EXPECT_EQ(both, 0);
  }
}

TEST_F(RenderedDemo, TheRecordingReadsBackWithItsTruth) {
  const recording::Recording rec = recording::OpenRecording(*dir_);
  const auto events = Events();
  ASSERT_EQ(static_cast<int>(rec.frames.size()), events["frames"].get<int>());
  EXPECT_NEAR(rec.fps(), 30, 1e-3);  // timestamps.csv has microseconds
  EXPECT_EQ(rec.intrinsics.camera.width, 320);
  EXPECT_NEAR(rec.intrinsics.camera.fx, 910.0 / 4, 1e-9);
  EXPECT_DOUBLE_EQ(rec.intrinsics.depth_scale, 0.001);
  const auto color = recording::ReadColor(rec, rec.frames[40]);
  const auto depth = recording::ReadDepthRaw(rec, rec.frames[40]);
  EXPECT_EQ(color.height(), 180);
  EXPECT_EQ(depth.width(), 320);
  // Labels: boxes and pieces in every frame; the hand only while it is there.
  const std::string hand_csv = ReadFile(*dir_ / "truth" / "hand.csv");
  std::istringstream lines(hand_csv);
  std::string line;
  std::getline(lines, line);
  int frames_with_hand = 0;
  for (int f = 0; std::getline(lines, line); ++f) {
    const bool present = line.find(",1,") != std::string::npos;
    const std::string labels =
        ReadFile(*dir_ / "truth" / "labels" / (recording::FrameName(f) + ".txt"));
    std::set<int> classes;
    std::istringstream label_lines(labels);
    for (std::string l; std::getline(label_lines, l);) classes.insert(std::stoi(l));
    const bool hand_label = classes.contains(6);
    if (!present) {
      EXPECT_FALSE(hand_label) << f;
    }
    frames_with_hand += hand_label;
    EXPECT_TRUE(classes.contains(0) && classes.contains(1)) << f;  // both boxes, always
  }
  EXPECT_GT(frames_with_hand, 100);
  EXPECT_THAT(ReadFile(*dir_ / "truth" / "data.yaml"), HasSubstr("6: hand"));
}

TEST_F(RenderedDemo, DepthIsRealisticAsThePaperMeasured) {
  // The paper: under half of the hand's depth readings valid, over 70% of the objects'.
  EXPECT_LT(summary_->hand_depth_valid, 0.5);
  EXPECT_GT(summary_->object_depth_valid, 0.7);
}

TEST(DemoDepth, StaticObjectsDepthEqualsARayCastOfTheirPoses) {
  const fs::path dir = TempDir("exact");
  std::vector<std::string> overrides = kSmall;
  for (const char* k : {"noise", "edges", "dark", "specular", "motion"})
    overrides.push_back(std::string("sensor.") + k + "=false");
  const DemoConfig config = LoadDemoConfig(kConfig, overrides);
  SimulateOptions o;
  o.out = dir;
  o.width = 320;
  o.height = 180;
  o.end_frame = 1;
  SimulateDemo(config, o);
  const auto objects = scene::LoadObjects(config.scene);
  const recording::Recording rec = recording::OpenRecording(dir);
  const auto depth = recording::ReadDepthMetres(rec, rec.frames[0]);
  const auto ids = render::ReadU16(dir / "truth" / "instance" / "000000.png");
  // camera_from_object of every instance in frame 0, from objects.csv.
  std::istringstream csv(ReadFile(dir / "truth" / "objects.csv"));
  std::string line;
  std::getline(csv, line);
  std::vector<std::pair<int, Pose>> poses;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) f.push_back(cell);
    if (f[0] != "0") break;
    int object = -1;
    for (std::size_t c = 0; c < objects.size(); ++c)
      if (objects[c].spec.name == f[3]) object = static_cast<int>(c);
    Pose p = Pose::Identity();
    p.translation() = Eigen::Vector3d(std::stod(f[4]), std::stod(f[5]), std::stod(f[6]));
    p.linear() =
        Eigen::Quaterniond(std::stod(f[7]), std::stod(f[8]), std::stod(f[9]), std::stod(f[10]))
            .toRotationMatrix();
    poses.emplace_back(object, p);
  }
  ASSERT_EQ(poses.size(), 4u);
  const CameraIntrinsics& cam = rec.intrinsics.camera;
  int checked = 0;
  for (int y = 0; y < cam.height; y += 3) {
    for (int x = 0; x < cam.width; x += 3) {
      const int id = ids.at(x, y);
      if (id == 0) continue;
      const Eigen::Vector3d ray = cam.Unproject(x, y, 1.0);  // z = 1: distance along it is depth
      double nearest = std::numeric_limits<double>::infinity();
      int nearest_id = 0;
      for (std::size_t k = 0; k < poses.size(); ++k) {
        const double t = RayMesh(objects[static_cast<std::size_t>(poses[k].first)].mesh,
                                 poses[k].second, Eigen::Vector3d::Zero(), ray);
        if (t < nearest) {
          nearest = t;
          nearest_id = static_cast<int>(k) + 1;
        }
      }
      if (nearest_id != id) continue;  // silhouette pixels: the two rasterisations may differ
      ASSERT_GT(depth.at(x, y), 0) << x << "," << y;
      EXPECT_NEAR(depth.at(x, y), nearest, 0.0015) << x << "," << y << " instance " << id;
      ++checked;
    }
  }
  EXPECT_GT(checked, 300);
  fs::remove_all(dir);
}

TEST(DemoBytes, SameSeedSameBytesHoweverTheFramesAreSplit) {
  const DemoConfig config = LoadDemoConfig(kConfig, kSmall);
  const fs::path a = TempDir("a"), b = TempDir("b");
  SimulateOptions o;
  o.width = 160;
  o.height = 90;
  o.out = a;
  o.end_frame = 50;
  SimulateDemo(config, o);
  o.out = b;
  o.first_frame = 25;
  SimulateDemo(config, o);  // the second half first, as another process would
  o.first_frame = 0;
  o.end_frame = 25;
  SimulateDemo(config, o);
  o.end_frame = 50;
  const SimulateSummary resumed = SimulateDemo(config, o);  // nothing left to do
  EXPECT_EQ(resumed.written, 0);
  EXPECT_EQ(resumed.skipped, 50);
  std::map<std::string, std::string> ta, tb;
  for (const auto& [root, tree] : {std::pair{a, &ta}, std::pair{b, &tb}})
    for (const auto& e : fs::recursive_directory_iterator(root))
      if (e.is_regular_file()) (*tree)[fs::relative(e.path(), root).string()] = ReadFile(e.path());
  ASSERT_EQ(ta.size(), tb.size());
  for (const auto& [name, bytes] : ta) EXPECT_TRUE(tb[name] == bytes) << name;
  EXPECT_TRUE(ta.contains("color/000049.png"));
  // Another seed into the same folder is refused, not mixed in.
  const DemoConfig other = LoadDemoConfig(kConfig, {"task.pieces=[cuboid, star]", "seed=2"});
  EXPECT_THAT([&] { SimulateDemo(other, o); },
              ::testing::ThrowsMessage<Error>(HasSubstr("holds a demonstration from another")));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(DemoRenderers, MotionBlurChangesColourOnlyAndThePathTracerAgreesOnDepth) {
  // Frame 150 of the default demo: the hand is carrying the cuboid.
  std::vector<std::string> overrides;
  for (const char* k : {"noise", "edges", "dark", "specular", "motion"})
    overrides.push_back(std::string("sensor.") + k + "=false");
  const auto run = [&](const std::string& name, std::vector<std::string> extra,
                       const std::string& renderer) {
    std::vector<std::string> all = overrides;
    all.insert(all.end(), extra.begin(), extra.end());
    SimulateOptions o;
    o.out = TempDir(name);
    o.width = 96;
    o.height = 54;
    o.first_frame = 150;
    o.end_frame = 151;
    o.renderer = renderer;
    SimulateDemo(LoadDemoConfig(kConfig, all), o);
    return o.out;
  };
  const fs::path sharp = run("sharp", {}, ""), blurred = run("blur", {"look.motion_blur=true"}, "");
  const fs::path traced = run("traced", {"look.spp=2"}, "pathtrace");
  EXPECT_NE(ReadFile(sharp / "color" / "000150.png"), ReadFile(blurred / "color" / "000150.png"));
  EXPECT_EQ(ReadFile(sharp / "depth" / "000150.png"), ReadFile(blurred / "depth" / "000150.png"));
  EXPECT_EQ(ReadFile(sharp / "truth" / "labels" / "000150.txt"),
            ReadFile(blurred / "truth" / "labels" / "000150.txt"));
  // Path-traced depth and ids against the rasterizer's: 1 mm (the quantum) where both see the
  // same instance.
  const auto d_r = render::ReadU16(sharp / "depth" / "000150.png");
  const auto d_p = render::ReadU16(traced / "depth" / "000150.png");
  const auto i_r = render::ReadU16(sharp / "truth" / "instance" / "000150.png");
  const auto i_p = render::ReadU16(traced / "truth" / "instance" / "000150.png");
  int same = 0, close = 0, both = 0;
  for (std::size_t i = 0; i < d_r.size(); ++i) {
    same += i_r.data()[i] == i_p.data()[i];
    if (i_r.data()[i] != i_p.data()[i] || !d_r.data()[i] || !d_p.data()[i]) continue;
    ++both;
    close += std::abs(int(d_r.data()[i]) - int(d_p.data()[i])) <= 1;
  }
  EXPECT_GE(same, 0.97 * d_r.size());
  EXPECT_GE(close, 0.99 * both);
  for (const auto& d : {sharp, blurred, traced}) fs::remove_all(d);
}

}  // namespace
}  // namespace cad2skill::demo
