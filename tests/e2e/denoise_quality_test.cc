// The denoiser's contract: at 16 samples plus denoising an image beats raw 64 samples in PSNR
// against a 1024-sample reference. Measured on a 128 x 96 crop (full 640 x 480 scale) of a
// dropped scene of the six built-in objects, to keep the reference affordable in a test.
#include <gtest/gtest.h>

#include "core/rng.h"
#include "dataset/drop_scenes.h"
#include "dataset/project_config.h"
#include "physics_drop/drop.h"
#include "render/denoise.h"
#include "render/randomize.h"

namespace cad2skill {
namespace {

TEST(DenoiseQuality, SixteenSamplesDenoisedBeatSixtyFourRaw) {
  const auto config =
      dataset::LoadProjectConfig(std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml");
  const auto objects = scene::LoadObjects(config.scene);
  const physics_drop::Dropper dropper(objects, config.scene.room, config.drop);
  const scene::SceneRecord record = dataset::DropScene(config, dropper, 0);
  std::vector<const Mesh*> meshes;
  for (const auto& o : objects) meshes.push_back(&o.mesh);
  render::PathTracer tracer(meshes);
  Rng rng(DeriveSeed(config.seed, RngStream::kMaterials, {0}));
  const auto randomized = render::RandomizeScene(record, config.render, nullptr, rng);
  tracer.SetScene(randomized.scene);
  Rng cam_rng(DeriveSeed(config.seed, RngStream::kCameras, {0, 0}));
  const CameraIntrinsics full = config.render.camera.intrinsics;
  const auto view = render::SampleView(tracer, randomized, config.render.camera, full, cam_rng);
  CameraIntrinsics crop = full;  // the centre 128 x 96 of the 640 x 480 image
  crop.width = 128;
  crop.height = 96;
  crop.cx -= (full.width - crop.width) / 2;
  crop.cy -= (full.height - crop.height) / 2;
  render::RenderSettings s;
  s.spp = 1024;
  s.seed = 7;
  const auto reference = tracer.Render(crop, view.world_from_camera, s);
  s.spp = 16;
  s.seed = 116;
  const auto r16 = tracer.Render(crop, view.world_from_camera, s);
  s.spp = 64;
  s.seed = 164;
  const auto r64 = tracer.Render(crop, view.world_from_camera, s);
  const double psnr16_denoised = render::Psnr(render::Denoise(r16), reference.color);
  const double psnr64_raw = render::Psnr(r64.color, reference.color);
  const double psnr16_raw = render::Psnr(r16.color, reference.color);
  RecordProperty("psnr16_raw", std::to_string(psnr16_raw));
  RecordProperty("psnr16_denoised", std::to_string(psnr16_denoised));
  RecordProperty("psnr64_raw", std::to_string(psnr64_raw));
  EXPECT_GT(psnr16_denoised, psnr64_raw);
  EXPECT_GT(psnr64_raw, psnr16_raw + 3);  // sanity: four times the samples, ~6 dB
}

}  // namespace
}  // namespace cad2skill
