#include "scene/scene_record.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <filesystem>
#include <limits>
#include <type_traits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/parse.h"

namespace cad2skill::scene {

using nlohmann::ordered_json;

std::string SceneToJson(const SceneRecord& s) {
  ordered_json j;
  j["format"] = "cad2skill.scene/1";
  j["scene"] = s.index;
  j["seed"] = s.seed;
  j["config_hash"] = s.config_hash;
  j["room"] = {{"half_extent_m", s.room.half_extent_m},
               {"wall_height_m", s.room.wall_height_m},
               {"light_height_m", s.room.light_height_m}};
  j["objects"] = ordered_json::array();
  for (const auto& o : s.objects) {
    ordered_json x = {{"name", o.name},
                      {"mesh", o.mesh.string()},
                      {"unit", std::string(assets::UnitName(o.load.unit))},
                      {"recenter", o.load.recenter},
                      {"cad_linear_deflection_m", o.load.linear_deflection_m},
                      {"cad_angular_deflection_rad", o.load.angular_deflection_rad},
                      {"color", o.color}};
    // Written only when set: the records of objects without them keep their bytes.
    if (o.color_to) x["color_to"] = *o.color_to;
    if (o.random_hue) x["random_hue"] = true;
    if (o.distractor) x["distractor"] = true;
    if (o.appearance != Appearance::kAuto) x["appearance"] = AppearanceName(o.appearance);
    if (o.missing_textures_warn) x["missing_textures"] = "warn";
    j["objects"].push_back(std::move(x));
  }
  j["instances"] = ordered_json::array();
  for (std::size_t i = 0; i < s.instances.size(); ++i) {
    const auto& inst = s.instances[i];
    j["instances"].push_back({{"id", i},
                              {"class_id", inst.object},
                              {"class", s.objects.at(static_cast<std::size_t>(inst.object)).name},
                              {"world_from_object", ToRowMajor(inst.world_from_object)},
                              {"at_rest", inst.at_rest},
                              {"left_room", inst.left_room}});
  }
  const auto& d = s.diagnostics;
  j["diagnostics"] = {{"simulated_time_s", d.simulated_time_s},
                      {"all_at_rest", d.all_at_rest},
                      {"max_penetration_m", d.max_penetration_m},
                      {"left_room", d.left_room},
                      {"not_placed", d.not_placed},
                      {"spawn_tries", d.spawn_tries}};
  return j.dump(2) + "\n";
}

namespace {

template <typename T>
T Get(const ordered_json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) {
    throw Error(fmt::format("{}: missing key '{}'", where, key));
  }
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // nlohmann converts a float to an integer with a cast: 1e300 would be undefined.
    const auto& v = j.at(key);
    bool fits = false;
    if (v.is_number_unsigned()) {
      fits = v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
    } else if (v.is_number_integer()) {
      const std::int64_t x = v.get<std::int64_t>();
      if constexpr (std::is_signed_v<T>)
        fits = x >= static_cast<std::int64_t>(std::numeric_limits<T>::min()) &&
               x <= static_cast<std::int64_t>(std::numeric_limits<T>::max());
      else
        fits = x >= 0 && static_cast<std::uint64_t>(x) <=
                             static_cast<std::uint64_t>(std::numeric_limits<T>::max());
    }
    if (!fits)
      throw Error(
          fmt::format("{}: key '{}': {} is not a whole number in range", where, key, v.dump()));
  }
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: key '{}': {}", where, key, e.what()));
  }
}

}  // namespace

SceneRecord SceneFromJson(const std::string& text, const std::string& source) {
  ordered_json j;
  try {
    j = ordered_json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", source, e.what()));
  }
  SceneRecord s;
  const std::string format = Get<std::string>(j, "format", source);
  if (format != "cad2skill.scene/1") {
    throw Error(
        fmt::format("{}: unknown format '{}' (expected cad2skill.scene/1)", source, format));
  }
  s.index = Get<int>(j, "scene", source);
  if (s.index < 0)
    throw Error(fmt::format("{}: key 'scene': {} is not a scene index", source, s.index));
  {
    // scene_NNNN.json holds scene NNNN: its index seeds the renders.
    const std::string stem = std::filesystem::path(source).stem().string();
    if (stem.rfind("scene_", 0) == 0 && stem.size() > 6 &&
        stem.find_first_not_of("0123456789", 6) == std::string::npos &&
        ParseInteger(stem.substr(6), source + ": file name", 0, INT_MAX) != s.index) {
      throw Error(fmt::format("{}: key 'scene' is {}, but the file is named for scene {}", source,
                              s.index, stem.substr(6)));
    }
  }
  s.seed = Get<std::uint64_t>(j, "seed", source);
  s.config_hash = Get<std::string>(j, "config_hash", source);
  const auto room = Get<ordered_json>(j, "room", source);
  s.room.half_extent_m = Get<double>(room, "half_extent_m", source + ": room");
  s.room.wall_height_m = Get<double>(room, "wall_height_m", source + ": room");
  s.room.light_height_m = Get<double>(room, "light_height_m", source + ": room");
  for (const double v : {s.room.half_extent_m, s.room.wall_height_m, s.room.light_height_m}) {
    if (!(v > 0) || !std::isfinite(v))
      throw Error(fmt::format("{}: room: sizes must be positive, got {}", source, v));
  }
  const auto objects = Get<ordered_json>(j, "objects", source);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const std::string where = fmt::format("{}: objects[{}]", source, i);
    const auto& o = objects[i];
    ObjectSpec spec;
    spec.name = Get<std::string>(o, "name", where);
    spec.mesh = Get<std::string>(o, "mesh", where);
    spec.load.unit = assets::ParseUnit(Get<std::string>(o, "unit", where));
    spec.load.recenter = Get<bool>(o, "recenter", where);
    spec.load.linear_deflection_m = Get<double>(o, "cad_linear_deflection_m", where);
    spec.load.angular_deflection_rad = Get<double>(o, "cad_angular_deflection_rad", where);
    spec.color = Get<std::array<double, 3>>(o, "color", where);
    if (o.contains("color_to")) spec.color_to = Get<std::array<double, 3>>(o, "color_to", where);
    if (o.contains("random_hue")) spec.random_hue = Get<bool>(o, "random_hue", where);
    if (o.contains("distractor")) spec.distractor = Get<bool>(o, "distractor", where);
    if (o.contains("appearance")) {
      const auto a = Get<std::string>(o, "appearance", where);
      if (a == "file") {
        spec.appearance = Appearance::kFile;
      } else if (a == "color") {
        spec.appearance = Appearance::kColor;
      } else if (a != "auto") {
        throw Error(fmt::format("{}: appearance must be auto, file or color, got '{}'", where, a));
      }
    }
    if (o.contains("missing_textures")) {
      const auto m = Get<std::string>(o, "missing_textures", where);
      if (m != "error" && m != "warn")
        throw Error(fmt::format("{}: missing_textures must be error or warn, got '{}'", where, m));
      spec.missing_textures_warn = m == "warn";
    }
    for (const auto& c : {std::optional(spec.color), spec.color_to}) {
      if (!c) continue;
      for (const double v : *c)
        if (!(v >= 0 && v <= 1))
          throw Error(fmt::format("{}: colours are linear RGB in [0, 1], got {}", where, v));
    }
    s.objects.push_back(std::move(spec));
  }
  const auto instances = Get<ordered_json>(j, "instances", source);
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const std::string where = fmt::format("{}: instances[{}]", source, i);
    const auto& in = instances[i];
    PlacedInstance p;
    p.object = Get<int>(in, "class_id", where);
    if (p.object < 0 || p.object >= static_cast<int>(s.objects.size())) {
      throw Error(fmt::format("{}: class_id {} out of range ({} objects)", where, p.object,
                              s.objects.size()));
    }
    const auto m = Get<std::array<double, 16>>(in, "world_from_object", where);
    p.world_from_object = FromRowMajor(m);
    const Eigen::Matrix3d r = p.world_from_object.linear();
    if (!std::all_of(m.begin(), m.end(), [](double v) { return std::isfinite(v); }) ||
        (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
        r.determinant() < 0 || m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1) {
      throw Error(
          fmt::format("{}: world_from_object is not a rigid transform (row-major 4x4 "
                      "with a rotation and a last row 0 0 0 1)",
                      where));
    }
    p.at_rest = Get<bool>(in, "at_rest", where);
    p.left_room = Get<bool>(in, "left_room", where);
    s.instances.push_back(p);
  }
  const auto d = Get<ordered_json>(j, "diagnostics", source);
  const std::string dw = source + ": diagnostics";
  s.diagnostics.simulated_time_s = Get<double>(d, "simulated_time_s", dw);
  s.diagnostics.all_at_rest = Get<bool>(d, "all_at_rest", dw);
  s.diagnostics.max_penetration_m = Get<double>(d, "max_penetration_m", dw);
  s.diagnostics.left_room = Get<std::vector<int>>(d, "left_room", dw);
  s.diagnostics.not_placed = Get<int>(d, "not_placed", dw);
  s.diagnostics.spawn_tries = Get<int>(d, "spawn_tries", dw);
  return s;
}

std::string ManifestToJson(const DatasetManifest& m) {
  ordered_json j;
  j["tool"] = "cad2skill";
  j["version"] = m.version;
  j["command"] = "generate";
  j["seed"] = m.seed;
  j["config_hash"] = m.config_hash;
  j["scenes"] = m.scenes;
  j["views"] = m.views;
  j["spp"] = m.spp;
  j["renderer"] = m.renderer;
  j["size"] = {m.width, m.height};
  j["names"] = m.names;
  return j.dump(2) + "\n";
}

DatasetManifest ManifestFromJson(const std::string& text, const std::string& source) {
  ordered_json j;
  try {
    j = ordered_json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", source, e.what()));
  }
  if (!j.is_object() || !j.contains("command") || j["command"] != "generate")
    throw Error(
        fmt::format("{}: not a `generate` manifest (no \"command\": \"generate\")", source));
  DatasetManifest m;
  m.version = Get<std::string>(j, "version", source);
  m.seed = Get<std::uint64_t>(j, "seed", source);
  m.config_hash = Get<std::string>(j, "config_hash", source);
  const auto count = [&](const char* key) {
    const auto& v = j.contains(key) ? j[key] : ordered_json();
    if (!v.is_number_integer() || v.get<std::int64_t>() < 1 || v.get<std::int64_t>() > INT_MAX)
      throw Error(fmt::format("{}: key '{}': {} is not a count of at least 1", source, key,
                              j.contains(key) ? v.dump() : "missing"));
    return static_cast<int>(v.get<std::int64_t>());
  };
  m.scenes = count("scenes");
  m.views = count("views");
  m.spp = count("spp");
  m.renderer = Get<std::string>(j, "renderer", source);
  const auto size = Get<ordered_json>(j, "size", source);
  if (!size.is_array() || size.size() != 2 || !size[0].is_number_integer() ||
      !size[1].is_number_integer() || size[0].get<std::int64_t>() < 1 ||
      size[1].get<std::int64_t>() < 1 || size[0].get<std::int64_t>() > 65536 ||
      size[1].get<std::int64_t>() > 65536)
    throw Error(
        fmt::format("{}: key 'size': {} is not [width, height] in pixels", source, size.dump()));
  m.width = size[0].get<int>();
  m.height = size[1].get<int>();
  const auto names = Get<ordered_json>(j, "names", source);
  if (!names.is_array() || names.empty())
    throw Error(fmt::format("{}: key 'names': not a list of class names", source));
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!names[i].is_string() || names[i].get<std::string>().empty())
      throw Error(
          fmt::format("{}: key 'names'[{}]: {} is not a class name", source, i, names[i].dump()));
    m.names.push_back(names[i].get<std::string>());
  }
  return m;
}

SceneRecord ReadSceneFile(const std::filesystem::path& file) {
  return SceneFromJson(ReadFile(file), file.string());
}

}  // namespace cad2skill::scene
