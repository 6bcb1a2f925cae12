#include "dataset/render_scenes.h"

#include <algorithm>
#include <chrono>
#include <functional>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "core/timer.h"
#include "render/denoise.h"
#include "render/image_io.h"
#include "render/object_look.h"
#include "render/path_tracer.h"
#include "render/randomize.h"
#include "render/rasterizer.h"
#include "render/renderer.h"
#include "scene/scene_record.h"
#include "train_export/bop.h"

namespace cad2skill::dataset {
namespace bop = train_export::bop;
namespace {

using Clock = SteadyClock;

}  // namespace

std::string SceneFolderName(int index) { return bop::Id(index); }

struct BopSceneRenderer::Impl {
  render::RenderSetup setup;
  std::unique_ptr<render::TextureLibrary> textures;
  std::unique_ptr<render::Renderer> images;
  // View sampling needs the path tracer's ray queries: the images' own, or one of its own
  // when the images are rasterized.
  std::unique_ptr<render::PathTracer> sampler;
  std::vector<const render::ObjectLook*> looks;
  CameraIntrinsics intrinsics;
  render::RenderSettings settings;
  int views = 0;
  std::string ext;

  Impl(const render::RenderSetup& s, const std::vector<const Mesh*>& meshes,
       const std::vector<const render::ObjectLook*>& object_looks)
      : setup(s), looks(object_looks) {
    views = setup.render.views;
    intrinsics = setup.camera.intrinsics;
    if (!setup.materials.textures_dir.empty()) {
      textures = std::make_unique<render::TextureLibrary>(setup.materials.textures_dir);
    }
    settings.spp = setup.render.spp;
    settings.max_bounces = setup.render.max_bounces;
    settings.light_selection = setup.render.light_selection;
    settings.threads = setup.render.threads;
    ext = setup.render.image_format == "png" ? ".png" : ".jpg";
    render::RasterSettings rs;
    rs.shadows = setup.render.raster_shadows;
    rs.ambient = static_cast<float>(setup.render.raster_ambient);
    images = render::MakeRenderer(setup.render.renderer, meshes, rs);
    if (!images->path_tracer()) sampler = std::make_unique<render::PathTracer>(meshes);
  }
};

render::RenderSetup WithOverrides(render::RenderSetup setup, const RenderOverrides& o) {
  if ((o.width > 0) != (o.height > 0)) {
    throw UsageError("--size needs both a width and a height (WxH)");
  }
  if (o.views > 0) setup.render.views = o.views;
  if (o.spp > 0) setup.render.spp = o.spp;
  if (!o.renderer.empty()) setup.render.renderer = o.renderer;
  if (o.width > 0) setup.camera.intrinsics = setup.camera.intrinsics.Resized(o.width, o.height);
  return setup;
}

BopSceneRenderer::BopSceneRenderer(const render::RenderSetup& setup,
                                   const std::vector<const Mesh*>& meshes,
                                   const std::vector<const render::ObjectLook*>& looks)
    : impl_(std::make_unique<Impl>(setup, meshes, looks)) {}

BopSceneRenderer::~BopSceneRenderer() = default;

void BopSceneRenderer::Render(const scene::SceneRecord& record, const std::filesystem::path& dir,
                              RenderRunSummary* summary) {
  const render::RenderSetup& setup = impl_->setup;
  render::Renderer& images = *impl_->images;
  const CameraIntrinsics& intrinsics = impl_->intrinsics;
  render::RenderSettings settings = impl_->settings;
  const int views = impl_->views;
  const std::string& ext = impl_->ext;
  const auto done_marker = dir / bop::kGtInfoFile;
  auto t0 = Clock::now();
  Rng scene_rng(
      DeriveSeed(record.seed, RngStream::kMaterials, {static_cast<std::uint64_t>(record.index)}));
  const render::RandomizedScene randomized =
      render::RandomizeScene(record, setup, impl_->textures.get(), scene_rng, impl_->looks);
  images.SetScene(randomized.scene);
  if (impl_->sampler) impl_->sampler->SetScene(randomized.scene);
  const render::PathTracer& tracer = impl_->sampler ? *impl_->sampler : *images.path_tracer();
  // gt index -> record instance index (instances that left the room are not drawn).
  std::vector<int> drawn;
  for (std::size_t i = 0; i < record.instances.size(); ++i) {
    if (!record.instances[i].left_room) drawn.push_back(static_cast<int>(i));
  }
  summary->times.setup += SecondsSince(t0);

  std::vector<bop::View> bop_views;
  for (int v = 0; v < views; ++v) {
    t0 = Clock::now();
    Rng cam_rng(
        DeriveSeed(record.seed, RngStream::kCameras,
                   {static_cast<std::uint64_t>(record.index), static_cast<std::uint64_t>(v)}));
    render::View view;
    try {
      view = render::SampleView(tracer, randomized, setup.camera, intrinsics, cam_rng);
    } catch (const Error& e) {
      throw Error(fmt::format("scene {}: view {}: {}", record.index, v, e.what()));
    }
    summary->times.cameras += SecondsSince(t0);

    t0 = Clock::now();
    settings.seed =
        DeriveSeed(record.seed, RngStream::kRender,
                   {static_cast<std::uint64_t>(record.index), static_cast<std::uint64_t>(v)});
    render::RenderResult result = images.Render(intrinsics, view.world_from_camera, settings);
    summary->rays += static_cast<double>(result.rays);
    summary->times.render += SecondsSince(t0);

    t0 = Clock::now();
    // The rasterizer's colour has no sampling noise to remove.
    const Image<float> color = setup.render.denoise && images.noisy()
                                   ? render::Denoise(result, setup.render.denoiser)
                                   : result.color;
    summary->times.denoise += SecondsSince(t0);

    t0 = Clock::now();
    std::vector<Image<std::uint8_t>> amodal;
    if (setup.render.amodal_masks) {
      for (std::size_t k = 0; k < drawn.size(); ++k) {
        amodal.push_back(
            images.RenderAmodalMask(static_cast<int>(k), intrinsics, view.world_from_camera));
      }
    }
    summary->times.masks += SecondsSince(t0);

    t0 = Clock::now();
    const std::string id = bop::Id(v);
    // The view's images (colour, depth and the AOVs), then each drawn instance's masks, as one
    // set of tasks on the render's threads (one file each; a failure is reported for the first
    // file in this order that failed).
    std::vector<std::function<void()>> writes = {
        [&] { render::WriteColor(color, dir / "rgb" / (id + ext), setup.render.jpeg_quality); },
        [&] {
          render::WriteDepth(result.depth, dir / "depth" / (id + ".png"),
                             setup.render.depth_scale_m);
        }};
    if (setup.render.aovs) {
      writes.push_back(
          [&] { render::WriteU16(result.instance, dir / "instance" / (id + ".png")); });
      writes.push_back([&] { render::WriteNormal(result.normal, dir / "normal" / (id + ".png")); });
      writes.push_back([&] { render::WriteLinear(result.albedo, dir / "albedo" / (id + ".png")); });
    }
    const Pose camera_from_world = view.world_from_camera.inverse();
    const int w = intrinsics.width, h = intrinsics.height;
    bop::View& bop_view = bop_views.emplace_back();
    bop_view.intrinsics = intrinsics;
    bop_view.camera_from_world = camera_from_world;
    bop_view.depth_scale_mm = setup.render.depth_scale_m * 1000.0;
    bop_view.instances.resize(drawn.size());
    const std::size_t image_writes = writes.size();
    ParallelFor(image_writes + drawn.size(), settings.threads, [&](std::size_t task) {
      if (task < image_writes) {
        writes[task]();
        return;
      }
      const std::size_t k = task - image_writes;
      const auto& inst = record.instances[static_cast<std::size_t>(drawn[k])];
      bop::Instance& bi = bop_view.instances[k];
      bi.camera_from_object = camera_from_world * inst.world_from_object;
      bi.obj_id = inst.object + 1;
      bi.instance_id = drawn[k];
      const auto visible_id = static_cast<std::uint16_t>(k + 1);
      Image<std::uint8_t> visib(w, h, 1, 0);
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          if (result.instance.at(x, y) == visible_id) {
            visib.at(x, y) = 255;
            ++bi.px_count_visib;
          }
        }
      }
      const std::string mask = bop::MaskName(v, static_cast<int>(k));
      render::WriteMask(visib, dir / "mask_visib" / mask);
      bi.bbox_visib = bop::MaskBox(visib);
      if (setup.render.amodal_masks) {
        const auto& full = amodal[k];
        for (std::size_t p = 0; p < full.size(); ++p) bi.px_count_all += full.data()[p] > 0;
        render::WriteMask(full, dir / "mask" / mask);
        bi.amodal = true;
        bi.bbox_obj = bop::MaskBox(full);
      }
    });
    summary->times.encode += SecondsSince(t0);
    ++summary->images;
    log::Debug("scene {} view {}: {} tries, {} instances visible, {:.1f} Mrays", record.index, v,
               view.tries, view.visible_instances, static_cast<double>(result.rays) / 1e6);
  }
  t0 = Clock::now();
  nlohmann::ordered_json meta;
  meta["scene"] = record.index;
  meta["room_material"] = randomized.room_material;
  meta["renderer"] = std::string(impl_->images->name());
  meta["point_of_interest"] = {randomized.point_of_interest.x(), randomized.point_of_interest.y(),
                               randomized.point_of_interest.z()};
  meta["classes"] = nlohmann::ordered_json::array();
  for (const auto& o : record.objects) meta["classes"].push_back(o.name);
  WriteFileAtomic(dir / "scene_meta.json", meta.dump(2) + "\n");
  const bop::SceneFiles files = bop::SceneJson(bop_views);
  WriteFileAtomic(dir / bop::kCameraFile, files.camera);
  WriteFileAtomic(dir / bop::kGtFile, files.gt);
  // Written last: its presence marks the scene as complete.
  WriteFileAtomic(done_marker, files.gt_info);
  summary->times.encode += SecondsSince(t0);
  ++summary->scenes;
}

RenderRunSummary RunRender(const render::RenderSetup& config, const RenderRunOptions& options) {
  const render::RenderSetup setup = WithOverrides(config, options.render);
  RenderRunSummary summary;
  // Folders stand for the scene_*.json files in them, in name order.
  std::vector<std::filesystem::path> scene_files;
  for (const auto& p : options.scenes) {
    if (!std::filesystem::is_directory(p)) {
      scene_files.push_back(p);
      continue;
    }
    std::vector<std::filesystem::path> found;
    for (const auto& e : std::filesystem::directory_iterator(p)) {
      const std::string name = e.path().filename().string();
      if (name.starts_with("scene_") && e.path().extension() == ".json") found.push_back(e.path());
    }
    if (found.empty()) throw Error(fmt::format("{}: no scene_*.json files in folder", p.string()));
    std::sort(found.begin(), found.end());
    scene_files.insert(scene_files.end(), found.begin(), found.end());
  }
  // Scenes of the same objects share one renderer (and its BVHs).
  std::vector<scene::LoadedObject> objects;
  std::vector<std::unique_ptr<render::ObjectLook>> looks;
  std::vector<scene::ObjectSpec> specs_of_objects;
  std::unique_ptr<BopSceneRenderer> renderer;
  for (const auto& scene_file : scene_files) {
    const scene::SceneRecord record = scene::ReadSceneFile(scene_file);
    const auto dir = options.out / SceneFolderName(record.index);
    if (std::filesystem::exists(dir / bop::kGtInfoFile)) {
      ++summary.skipped;
      continue;
    }
    const auto t0 = Clock::now();
    const bool same =
        renderer && specs_of_objects.size() == record.objects.size() &&
        std::equal(specs_of_objects.begin(), specs_of_objects.end(), record.objects.begin(),
                   [](const auto& a, const auto& b) {
                     return a.name == b.name && a.mesh == b.mesh && a.load.unit == b.load.unit &&
                            a.load.recenter == b.load.recenter && a.appearance == b.appearance &&
                            a.missing_textures_warn == b.missing_textures_warn;
                   });
    if (!same) {
      renderer.reset();
      scene::SceneSpec spec;
      spec.objects = record.objects;
      spec.room = record.room;
      objects = scene::LoadObjects(spec);
      looks = render::LoadObjectLooks(objects);
      specs_of_objects = record.objects;
      std::vector<const Mesh*> meshes;
      for (const auto& o : objects) meshes.push_back(&o.mesh);
      renderer = std::make_unique<BopSceneRenderer>(setup, meshes, render::LookPointers(looks));
    }
    summary.times.setup += SecondsSince(t0);
    try {
      renderer->Render(record, dir, &summary);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", scene_file.string(), e.what()));
    }
  }
  const StageTimes& t = summary.times;
  log::Info(
      "render: {} image(s) in {} scene(s) ({} already done) -> {}; seconds: setup {:.2f}, "
      "cameras {:.2f}, render {:.2f}, denoise {:.2f}, masks {:.2f}, encode {:.2f}",
      summary.images, summary.scenes, summary.skipped, options.out.string(), t.setup, t.cameras,
      t.render, t.denoise, t.masks, t.encode);
  return summary;
}

}  // namespace cad2skill::dataset
