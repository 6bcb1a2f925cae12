// The objects of a run and the room they are dropped into, as read from a config.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "assets/mesh_loader.h"
#include "core/config.h"
#include "core/distribution.h"
#include "core/mesh.h"

namespace cad2skill::scene {

enum class CollisionMode { kAuto, kHull, kDecomposition };

// Where an object's look comes from. kAuto: the file's materials when the file has its own
// (render::HasOwnMaterials), else `color`; an object whose config gives `color` and no
// `appearance` is kColor (the colour is an override).
enum class Appearance { kAuto, kFile, kColor };
const char* AppearanceName(Appearance a);

// One CAD object (a class). Instances of it in a scene share its mesh.
struct ObjectSpec {
  std::string name;                                    // class name, as in the dataset's `names`
  std::filesystem::path mesh;                          // resolved against the config file's folder
  assets::LoadOptions load;                            // unit, recentring, CAD tessellation
  std::array<double, 3> color = {0.7, 0.7, 0.7};       // linear RGB base colour
  Distribution instances = Distribution::Constant(1);  // instances per scene
  CollisionMode collision = CollisionMode::kAuto;
  // A distractor is dropped, rendered and in the BOP ground truth like a class, but has no
  // class: no YOLO label, not in `names` (the detector learns it is background). Distractors
  // come after the classes (ReadSceneSpec keeps that order), so a class's index is its object
  // index and its BOP obj_id that index + 1.
  bool distractor = false;
  // Per instance, the base colour drawn uniformly between `color` and `color_to` (before the
  // materials' jitter); unset: `color`.
  std::optional<std::array<double, 3>> color_to;
  // Per instance, the base colour's hue drawn uniformly (its saturation and value kept).
  bool random_hue = false;
  Appearance appearance = Appearance::kAuto;
  // A texture of the file's materials that is missing or cannot be decoded: an error (false),
  // or a warning and the material's flat factor (true; `missing_textures: warn`).
  bool missing_textures_warn = false;
};

// The room of BlenderProc's BOP-challenge recipe: a square floor at z = 0 centred on the
// origin, four walls, a ceiling light plane above.
struct RoomSpec {
  double half_extent_m = 2.0;  // floor from -h to h in x and y
  double wall_height_m = 4.0;
  double light_height_m = 10.0;
};

struct SceneSpec {
  std::vector<ObjectSpec> objects;
  RoomSpec room;
};

// Reads `objects:` and `room:` from the root of a config. Violations are recorded in the
// document (nothing is thrown here); the caller calls ThrowIfErrors.
// With `check_mesh_files`, a mesh path that does not name an existing file is one of them
// (the project and demonstration configs check; a config read for its structure alone need not).
SceneSpec ReadSceneSpec(ConfigNode& root, bool check_mesh_files = false);

// An object with its mesh loaded.
struct LoadedObject {
  ObjectSpec spec;
  Mesh mesh;
  assets::LoadReport report;
};

// Loads every object's mesh; throws Error naming the object and file on failure.
std::vector<LoadedObject> LoadObjects(const SceneSpec& spec);

// Index of the class called `name`, or -1 (a distractor is no class).
int FindClass(const SceneSpec& spec, std::string_view name);

// The class names, in class order: the objects that are not distractors.
std::vector<std::string> ClassNames(const std::vector<ObjectSpec>& objects);

}  // namespace cad2skill::scene
