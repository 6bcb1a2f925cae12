#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "assets/primitives.h"
#include "core/config.h"
#include "core/error.h"
#include "scene/scene_config.h"
#include "scene/scene_record.h"

namespace cad2skill::scene {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<std::string> Issues(const std::string& yaml) {
  try {
    auto doc = ConfigDocument::LoadString(yaml, "s.yaml");
    auto root = doc.Root();
    ReadSceneSpec(root);
    root.Finish();
    doc.ThrowIfErrors();
  } catch (const ConfigError& e) {
    return e.issues();
  }
  return {};
}

// A valid config's scene spec (throws on a problem).
SceneSpec Read(const std::string& yaml) {
  auto doc = ConfigDocument::LoadString(yaml, "s.yaml");
  auto root = doc.Root();
  const SceneSpec spec = ReadSceneSpec(root);
  doc.ThrowIfErrors();
  return spec;
}

TEST(SceneSpec, ReadsObjectsWithDefaults) {
  const SceneSpec spec = Read(
      "objects:\n"
      "  - {name: a, mesh: /m/a.stl}\n"
      "  - {name: b, mesh: b.obj, unit: cm, color: [0.1, 0.2, 0.3], instances: {integers: [2, "
      "3]}}\n");
  ASSERT_EQ(spec.objects.size(), 2u);
  EXPECT_EQ(spec.objects[0].load.unit, assets::Unit::kMillimetre);
  EXPECT_EQ(spec.objects[0].mesh, "/m/a.stl");
  EXPECT_EQ(spec.objects[1].load.unit, assets::Unit::kCentimetre);
  EXPECT_TRUE(spec.objects[1].mesh.is_absolute());  // resolved against the config's folder
  EXPECT_EQ(spec.objects[1].instances.kind(), Distribution::Kind::kIntegers);
  EXPECT_EQ(FindClass(spec, "b"), 1);
  EXPECT_EQ(FindClass(spec, "zzz"), -1);
  EXPECT_EQ(spec.room.half_extent_m, 2.0);
}

TEST(SceneSpec, DistractorsComeAfterTheClassesAndAreNoClass) {
  const SceneSpec spec = Read(
      "objects:\n"
      "  - {name: arm, mesh: arm.obj, distractor: true, color: [0.6, 0.06, 0.06],\n"
      "     color_to: [0.03, 0.027, 0.027], random_hue: true}\n"
      "  - {name: a, mesh: a.obj}\n"
      "  - {name: cup, mesh: cup.obj, distractor: true}\n"
      "  - {name: b, mesh: b.obj}\n");
  std::vector<std::string> order;
  for (const auto& o : spec.objects) order.push_back(o.name);
  EXPECT_THAT(order, ElementsAre("a", "b", "arm", "cup"));
  EXPECT_THAT(ClassNames(spec.objects), ElementsAre("a", "b"));
  EXPECT_EQ(FindClass(spec, "b"), 1);
  EXPECT_EQ(FindClass(spec, "arm"), -1);
  ASSERT_TRUE(spec.objects[2].color_to.has_value());
  EXPECT_EQ((*spec.objects[2].color_to)[1], 0.027);
  EXPECT_TRUE(spec.objects[2].random_hue);
  EXPECT_FALSE(spec.objects[3].random_hue);
  EXPECT_FALSE(spec.objects[3].color_to.has_value());

  EXPECT_THAT(Issues("objects:\n  - {name: a, mesh: a.obj, distractor: true}\n"),
              ElementsAre("s.yaml:2:3: objects: every object is a distractor: at least one must "
                          "be a class"));
  EXPECT_THAT(Issues("objects:\n  - {name: a, mesh: a.obj, color_to: [0, 2, 0]}\n"),
              ElementsAre(HasSubstr("objects[0].color_to")));
}

TEST(SceneSpec, ErrorsArePinned) {
  EXPECT_THAT(Issues("objects:\n  - {name: a, mesh: a.obj, unit: feet}\n  - {name: a}\n"),
              ElementsAre("s.yaml:2:34: objects[0].unit: 'feet' is not one of: mm, cm, m, in",
                          "s.yaml:3:12: objects[1].name: duplicate class name 'a'",
                          "s.yaml:3:5: objects[1].mesh: required: the path of a mesh or CAD file"));
  EXPECT_THAT(Issues("room: {half_extent_m: -1}\n"),
              ElementsAre("s.yaml:1:1: objects: required: a list of objects (name, mesh, ...)",
                          "s.yaml:1:23: room.half_extent_m: -1 is out of range [0.05, 100]"));
  EXPECT_THAT(Issues("objects:\n  - {name: a, mesh: a.obj, instances: {uniform: [1, 2]}}\n"),
              ElementsAre("s.yaml:2:39: objects[0].instances: must be an integer, "
                          "{integers: [lo, hi]} or {choice: [...]}"));
  EXPECT_THAT(Issues("objects:\n  - {name: a, mesh: a.obj, instances: 1.5}\n"),
              ElementsAre("s.yaml:2:39: objects[0].instances: counts are whole numbers, got 1.5"));
  EXPECT_THAT(Issues("objects:\n  - {name: a, mesh: a.obj, instances: {choice: [1, 2.5]}}\n"),
              ElementsAre(::testing::HasSubstr("counts are whole numbers, got 2.5")));
}

TEST(SceneRecord, JsonRoundTrip) {
  SceneRecord s;
  s.index = 3;
  s.seed = 99;
  s.config_hash = "abc";
  ObjectSpec o;
  o.name = "cuboid";
  o.mesh = "/x/cuboid.obj";
  o.load.unit = assets::Unit::kCentimetre;
  o.color = {0.1, 0.2, 0.3};
  ObjectSpec d = o;  // a distractor with a colour range and any hue
  d.name = "arm";
  d.distractor = true;
  d.color_to = std::array<double, 3>{0.5, 0.25, 0.125};
  d.random_hue = true;
  s.objects = {o, d};
  PlacedInstance p;
  p.object = 0;
  p.world_from_object = Pose(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  p.world_from_object.translation() = Eigen::Vector3d(0.1, -0.2, 1.0 / 3.0);
  p.at_rest = true;
  s.instances = {p, p};
  s.diagnostics.simulated_time_s = 3.5;
  s.diagnostics.left_room = {1};
  const std::string json = SceneToJson(s);
  const SceneRecord r = SceneFromJson(json, "mem");
  EXPECT_EQ(r.index, 3);
  EXPECT_EQ(r.objects[0].load.unit, assets::Unit::kCentimetre);
  EXPECT_FALSE(r.objects[0].distractor);
  EXPECT_FALSE(r.objects[0].color_to.has_value());
  EXPECT_TRUE(r.objects[1].distractor);
  EXPECT_TRUE(r.objects[1].random_hue);
  EXPECT_EQ(r.objects[1].color_to, d.color_to);
  // An object without them writes none of the keys (older records keep their bytes).
  EXPECT_EQ(json.find("distractor"), json.rfind("distractor"));
  EXPECT_EQ(ToRowMajor(r.instances[1].world_from_object), ToRowMajor(p.world_from_object));
  EXPECT_EQ(r.diagnostics.left_room, std::vector<int>{1});
  EXPECT_EQ(SceneToJson(r), json);
}

TEST(SceneRecord, MalformedFilesNameTheKey) {
  try {
    SceneFromJson("{\"format\": \"cad2skill.scene/1\", \"scene\": 1}", "x.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "x.json: missing key 'seed'");
  }
  try {
    SceneFromJson("{not json", "y.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("y.json: not valid JSON"));
  }
}

// A scene file with "scene": -7 was accepted (issue 21); so were a pose that is not rigid and a
// file holding another scene than its name says.
TEST(DatasetManifest, RoundTripAndErrorsNameTheKey) {
  DatasetManifest m;
  m.version = "0.1.0";
  m.seed = 7;
  m.config_hash = "abc";
  m.scenes = 4;
  m.views = 2;
  m.spp = 16;
  m.renderer = "pathtrace";
  m.width = 80;
  m.height = 60;
  m.names = {"a", "b: c"};
  const std::string text = ManifestToJson(m);
  const DatasetManifest back = ManifestFromJson(text, "manifest.json");
  EXPECT_EQ(ManifestToJson(back), text);
  EXPECT_EQ(back.names, m.names);
  EXPECT_EQ(back.width, 80);
  const auto error = [](std::string from, const std::string& to) {
    static const std::string good = ManifestToJson([] {
      DatasetManifest g;
      g.version = "1";
      g.scenes = g.views = g.spp = 1;
      g.width = g.height = 8;
      g.names = {"x"};
      return g;
    }());
    std::string changed = good;
    const auto at = changed.find(from);
    if (at == std::string::npos) return std::string("pattern not in the manifest: ") + from;
    changed.replace(at, from.size(), to);
    try {
      ManifestFromJson(changed, "m.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("\"scenes\": 1", "\"scenes\": \"1\""),
            "m.json: key 'scenes': \"1\" is not a count of at least 1");
  EXPECT_EQ(error("\"views\": 1", "\"views\": 0"),
            "m.json: key 'views': 0 is not a count of at least 1");
  EXPECT_THAT(error("\"x\"", "7"), HasSubstr("m.json: key 'names'[0]: 7 is not a class name"));
  EXPECT_THAT(error("\"generate\"", "\"train\""), HasSubstr("m.json: not a `generate` manifest"));
  EXPECT_THAT(error("{", "["), HasSubstr("m.json: not valid JSON"));
}

TEST(SceneRecord, ImpossibleValuesAreErrors) {
  SceneRecord s;
  s.index = 3;
  ObjectSpec o;
  o.name = "cuboid";
  o.mesh = "/x/cuboid.obj";
  ObjectSpec d = o;  // a distractor with a colour range and any hue
  d.name = "arm";
  d.distractor = true;
  d.color_to = std::array<double, 3>{0.5, 0.25, 0.125};
  d.random_hue = true;
  s.objects = {o, d};
  PlacedInstance p;
  p.object = 0;
  s.instances = {p};
  const std::string good = SceneToJson(s);
  EXPECT_EQ(SceneFromJson(good, "out/scene_0003.json").index, 3);
  auto message = [](const std::string& json, const std::string& source) -> std::string {
    try {
      SceneFromJson(json, source);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  auto with = [&](const std::string& from, const std::string& to) {
    std::string j = good;
    const auto at = j.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return j.replace(at, from.size(), to);
  };
  EXPECT_EQ(message(good, "out/scene_0004.json"),
            "out/scene_0004.json: key 'scene' is 3, but the file is named for scene 0004");
  EXPECT_EQ(message(with("\"scene\": 3", "\"scene\": -7"), "s.json"),
            "s.json: key 'scene': -7 is not a scene index");
  EXPECT_THAT(message(with("\"half_extent_m\": 2.0", "\"half_extent_m\": -1"), "s.json"),
              HasSubstr("s.json: room: sizes must be positive, got -1"));
  // A float where a whole number belongs: nlohmann would cast 1e300 to int (undefined).
  EXPECT_EQ(message(with("\"scene\": 3", "\"scene\": 1e300"), "s.json"),
            "s.json: key 'scene': 1e+300 is not a whole number in range");
  EXPECT_EQ(message(with("\"scene\": 3", "\"scene\": 3.5"), "s.json"),
            "s.json: key 'scene': 3.5 is not a whole number in range");
  SceneRecord scaled = s;
  scaled.instances[0].world_from_object.linear() *= 2;
  EXPECT_THAT(message(SceneToJson(scaled), "s.json"),
              HasSubstr("s.json: instances[0]: world_from_object is not a rigid transform"));
}

}  // namespace
}  // namespace cad2skill::scene

namespace cad2skill::scene {
namespace {

// A 20,000 km cube (a unit mistake) was dropped into the 4 m room and labelled; a part under a
// tenth of a millimetre is one too.
TEST(LoadObjects, PartsLargerThanHalfTheRoomOrUnderATenthOfAMillimetreAreErrors) {
  const auto dir = std::filesystem::temp_directory_path() / "cad2skill_scene_sizes";
  std::filesystem::create_directories(dir);
  assets::WriteObj(assets::MakeBox({2e10, 2e10, 2e10}), dir / "huge.obj");
  assets::WriteObj(assets::MakeBox({0.05, 0.05, 0.05}), dir / "speck.obj");
  assets::WriteObj(assets::MakeBox({50, 30, 20}), dir / "part.obj");
  auto load = [&](const std::string& file, assets::Unit unit) -> std::string {
    SceneSpec spec;
    ObjectSpec o;
    o.name = "p";
    o.mesh = dir / file;
    o.load.unit = unit;
    spec.objects.push_back(o);
    try {
      LoadObjects(spec);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_THAT(load("huge.obj", assets::Unit::kMillimetre),
              ::testing::HasSubstr("object 'p': " + (dir / "huge.obj").string() +
                                   " is 2e+07 x 2e+07 x 2e+07 m (read with unit: mm), larger "
                                   "than half the room (2 m)"));
  EXPECT_THAT(load("speck.obj", assets::Unit::kMillimetre),
              ::testing::HasSubstr("under 0.1 mm across"));
  EXPECT_EQ(load("part.obj", assets::Unit::kMillimetre), "");
  // The same part read in metres is 50 m long.
  EXPECT_THAT(load("part.obj", assets::Unit::kMetre),
              ::testing::HasSubstr("check the object's `unit`"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cad2skill::scene
