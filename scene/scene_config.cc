#include "scene/scene_config.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"

namespace cad2skill::scene {

const char* AppearanceName(Appearance a) {
  switch (a) {
    case Appearance::kAuto:
      return "auto";
    case Appearance::kFile:
      return "file";
    case Appearance::kColor:
      return "color";
  }
  return "?";
}

SceneSpec ReadSceneSpec(ConfigNode& root, bool check_mesh_files) {
  SceneSpec spec;
  std::set<std::string> names;
  auto objects = root.Sequence("objects");
  if (!root.Has("objects")) root.Fail("objects", "required: a list of objects (name, mesh, ...)");
  for (auto& node : objects) {
    ObjectSpec o;
    node.Read("name", &o.name);
    if (o.name.empty()) node.Fail("name", "required: the class name");
    if (!o.name.empty() && !names.insert(o.name).second) {
      node.Fail("name", fmt::format("duplicate class name '{}'", o.name));
    }
    node.ReadPath("mesh", &o.mesh);
    if (o.mesh.empty()) {
      node.Fail("mesh", "required: the path of a mesh or CAD file");
    } else if (check_mesh_files) {
      std::error_code ec;
      if (!std::filesystem::exists(o.mesh, ec))
        node.Fail("mesh", fmt::format("no such file: {}", o.mesh.string()));
      else if (std::filesystem::is_directory(o.mesh, ec))
        node.Fail("mesh", fmt::format("{} is a folder, not a mesh file", o.mesh.string()));
    }
    std::string unit = "mm";
    node.Read("unit", &unit, {"mm", "cm", "m", "in"});
    o.load.unit = assets::ParseUnit(unit == "" ? "mm" : unit);
    node.Read("recenter", &o.load.recenter);
    node.Read("cad_linear_deflection_m", &o.load.linear_deflection_m, Range::Positive());
    node.Read("cad_angular_deflection_rad", &o.load.angular_deflection_rad,
              Range{0.0, 3.14159, true});
    std::vector<double> color(o.color.begin(), o.color.end());
    node.Read("color", &color, 3, Range::Closed(0, 1));
    std::copy(color.begin(), color.end(), o.color.begin());
    node.Read("instances", &o.instances, Range::Closed(0, 1000));
    if (o.instances.kind() != Distribution::Kind::kConstant &&
        o.instances.kind() != Distribution::Kind::kIntegers &&
        o.instances.kind() != Distribution::Kind::kChoice) {
      node.Fail("instances", "must be an integer, {integers: [lo, hi]} or {choice: [...]}");
    } else {
      // Counts are whole numbers: 1.5 is an error, not 2 (or 1).
      for (const double v : o.instances.params())
        if (v != std::floor(v)) {
          node.Fail("instances", fmt::format("counts are whole numbers, got {}", v));
          break;
        }
    }
    if (node.Has("color_to")) {
      std::vector<double> to(3, 0.0);
      node.Read("color_to", &to, 3, Range::Closed(0, 1));
      o.color_to = std::array<double, 3>{to[0], to[1], to[2]};
    }
    node.Read("random_hue", &o.random_hue);
    std::string collision = "auto";
    node.Read("collision", &collision, {"auto", "hull", "decomposition"});
    o.collision = collision == "hull"            ? CollisionMode::kHull
                  : collision == "decomposition" ? CollisionMode::kDecomposition
                                                 : CollisionMode::kAuto;
    node.Read("distractor", &o.distractor);
    std::string appearance = node.Has("color") ? "color" : "auto";
    node.Read("appearance", &appearance, {"auto", "file", "color"});
    o.appearance = appearance == "file"    ? Appearance::kFile
                   : appearance == "color" ? Appearance::kColor
                                           : Appearance::kAuto;
    std::string missing = "error";
    node.Read("missing_textures", &missing, {"error", "warn"});
    o.missing_textures_warn = missing == "warn";
    node.Finish();
    spec.objects.push_back(std::move(o));
  }
  // Classes first, then the distractors, each in the config's order.
  std::stable_partition(spec.objects.begin(), spec.objects.end(),
                        [](const ObjectSpec& o) { return !o.distractor; });
  if (!spec.objects.empty() && spec.objects.front().distractor)
    root.Fail("objects", "every object is a distractor: at least one must be a class");
  auto room = root.Map("room");
  room.Read("half_extent_m", &spec.room.half_extent_m, Range{0.05, 100, false});
  room.Read("wall_height_m", &spec.room.wall_height_m, Range{0.05, 100, false});
  room.Read("light_height_m", &spec.room.light_height_m, Range{0.05, 1000, false});
  room.Finish();
  return spec;
}

std::vector<LoadedObject> LoadObjects(const SceneSpec& spec) {
  std::vector<LoadedObject> out;
  for (const auto& o : spec.objects) {
    LoadedObject lo;
    lo.spec = o;
    try {
      lo.mesh = assets::LoadMesh(o.mesh, o.load, &lo.report);
    } catch (const Error& e) {
      throw Error(fmt::format("object '{}': {}", o.name, e.what()));
    }
    const Eigen::Vector3d size = Bounds(lo.mesh).Size();
    log::Debug("object '{}': {} triangles, bounds {:.4f} x {:.4f} x {:.4f} m", o.name,
               lo.mesh.NumTriangles(), size.x(), size.y(), size.z());
    // A part larger than half the room, or under a tenth of a millimetre, is a unit mistake
    // (or not a part): it would be dropped and labelled as if it were one.
    const double room = std::min(2 * spec.room.half_extent_m, spec.room.wall_height_m);
    if (size.maxCoeff() > room / 2 || size.maxCoeff() < 1e-4) {
      throw Error(fmt::format(
          "object '{}': {} is {:.4g} x {:.4g} x {:.4g} m (read with unit: {}), {} (room: "
          "half_extent_m {}, wall_height_m {}); check the object's `unit` (mm, cm, m, in)",
          o.name, o.mesh.string(), size.x(), size.y(), size.z(), assets::UnitName(o.load.unit),
          size.maxCoeff() < 1e-4 ? "under 0.1 mm across"
                                 : fmt::format("larger than half the room ({} m)", room / 2),
          spec.room.half_extent_m, spec.room.wall_height_m));
    }
    out.push_back(std::move(lo));
  }
  return out;
}

int FindClass(const SceneSpec& spec, std::string_view name) {
  for (std::size_t i = 0; i < spec.objects.size(); ++i) {
    if (spec.objects[i].name == name && !spec.objects[i].distractor) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> ClassNames(const std::vector<ObjectSpec>& objects) {
  std::vector<std::string> names;
  for (const auto& o : objects)
    if (!o.distractor) names.push_back(o.name);
  return names;
}

}  // namespace cad2skill::scene
