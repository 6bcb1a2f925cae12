// The render stage: dropped scenes to photorealistic images with exact depth and masks, in the
// BOP layout (rgb/, depth/, mask/, mask_visib/, scene_camera.json, scene_gt.json,
// scene_gt_info.json), one folder per scene.
#pragma once

#include <filesystem>
#include <memory>
#include <vector>

#include "core/mesh.h"
#include "render/material.h"
#include "render/render_config.h"
#include "scene/scene_record.h"

namespace cad2skill::dataset {

// The render settings a run may override (the CLI's flags, the pipeline's generate section);
// 0 or "": the config's.
struct RenderOverrides {
  int views = 0;         // render.views
  int spp = 0;           // render.spp
  std::string renderer;  // render.renderer: pathtrace or raster
  int width = 0;         // camera.width / height (intrinsics scaled to the new size)
  int height = 0;
};

// The config's render setup with the overrides applied: the one place where "0 means the
// config" is resolved. Throws UsageError for a size with one side.
render::RenderSetup WithOverrides(render::RenderSetup setup, const RenderOverrides& overrides);

struct RenderRunOptions {
  std::vector<std::filesystem::path> scenes;  // scene_NNNN.json files from `drop`
  std::filesystem::path out;
  RenderOverrides render;
};

// Seconds spent per stage, summed over the images.
struct StageTimes {
  double setup = 0;    // meshes, BVHs, randomization
  double cameras = 0;  // view sampling
  double render = 0;   // path tracing and exact AOVs
  double denoise = 0;
  double masks = 0;   // amodal masks
  double encode = 0;  // image and JSON writing

  StageTimes& operator+=(const StageTimes& o) {
    setup += o.setup;
    cameras += o.cameras;
    render += o.render;
    denoise += o.denoise;
    masks += o.masks;
    encode += o.encode;
    return *this;
  }
};

struct RenderRunSummary {
  int scenes = 0;
  int skipped = 0;  // already complete (resumed run)
  int images = 0;
  double rays = 0;
  StageTimes times;
};

// Folder of scene `index` in the output: 000003.
std::string SceneFolderName(int index);

// Renders scenes of one set of objects into BOP scene folders; the meshes' BVHs are built once.
class BopSceneRenderer {
 public:
  // `setup` with its overrides applied (WithOverrides); `meshes` are indexed by class id and must
  // outlive the renderer.
  // `looks`: one per mesh, null for one drawn in its colour (render::LoadObjectLooks), or empty;
  // they too must outlive the renderer.
  BopSceneRenderer(const render::RenderSetup& setup, const std::vector<const Mesh*>& meshes,
                   const std::vector<const render::ObjectLook*>& looks = {});
  ~BopSceneRenderer();
  // Renders every view of `record` into `dir` (scene_gt_info.json written last). Adds to the
  // summary's counts and stage times.
  void Render(const scene::SceneRecord& record, const std::filesystem::path& dir,
              RenderRunSummary* summary);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

RenderRunSummary RunRender(const render::RenderSetup& setup, const RenderRunOptions& options);

}  // namespace cad2skill::dataset
