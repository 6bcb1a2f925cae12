// One random draw per scene of everything the BOP-challenge recipe randomizes: the room's
// material, the ceiling light, the point light, the objects' materials; and camera views on a
// shell around a point of interest, rejected when too close to something or when too few
// instances are visible.
#pragma once

#include <map>
#include <memory>
#include <vector>

#include "core/pose.h"
#include "core/rng.h"
#include "render/path_tracer.h"
#include "render/render_config.h"
#include "scene/scene_record.h"

namespace cad2skill::render {

// Texture sets of a cc_textures folder, loaded on first use and kept.
class TextureLibrary {
 public:
  explicit TextureLibrary(const std::filesystem::path& folder);  // throws when none is usable
  std::size_t size() const { return assets_.size(); }
  const TextureSet& Get(std::size_t index);

 private:
  std::vector<std::filesystem::path> assets_;
  std::map<std::size_t, std::unique_ptr<TextureSet>> loaded_;
};

struct RandomizedScene {
  RenderScene scene;
  Eigen::Vector3d point_of_interest = Eigen::Vector3d::Zero();
  std::string room_material;  // family or texture asset name
};

// Draws the scene's materials and lights from `rng`. Instance meshes are the record's object
// indices. `looks` (one per object, or empty): an object with a look is drawn with its file's
// materials, jittered per instance (materials.file_*); the others with their colour. Instances
// that left the room are not drawn.
RandomizedScene RandomizeScene(const scene::SceneRecord& record, const RenderSetup& setup,
                               TextureLibrary* textures, Rng& rng,
                               const std::vector<const ObjectLook*>& looks = {});

struct View {
  Pose world_from_camera = Pose::Identity();
  int tries = 0;
  int visible_instances = 0;
};

// Camera looking at `target` from `eye`, rotated by `inplane_rad` about its optical axis
// (OpenCV frame: x right, y down, z forward; world z up).
Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double inplane_rad);

// Samples a view for the scene set in `tracer`. Throws Error after camera.max_tries rejected
// poses, saying why they were rejected.
View SampleView(const PathTracer& tracer, const RandomizedScene& scene, const CameraConfig& camera,
                const CameraIntrinsics& intrinsics, Rng& rng);

}  // namespace cad2skill::render
