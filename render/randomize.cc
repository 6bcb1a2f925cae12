#include "render/randomize.h"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "core/color.h"
#include "core/error.h"

namespace cad2skill::render {
namespace {

Eigen::Vector3f DrawColor(const Distribution& d, Rng& rng) {
  const float r = static_cast<float>(d.Sample(rng));
  const float g = static_cast<float>(d.Sample(rng));
  const float b = static_cast<float>(d.Sample(rng));
  return {r, g, b};
}

double Deg(double d) { return d * std::numbers::pi / 180.0; }

// An instance's material from its class colour: the colour (or one drawn between `color` and
// `color_to`, or of a random hue) with a jitter per channel, random roughness, specular and
// metallic.
SurfaceMaterial ColorMaterial(const scene::ObjectSpec& spec, const MaterialsConfig& mc, Rng& rng) {
  SurfaceMaterial m;
  // The base colour: the class's, or drawn per instance (a range, any hue); no draws for a
  // plain colour, so its scenes keep their bytes.
  Eigen::Vector3d base(spec.color[0], spec.color[1], spec.color[2]);
  if (spec.color_to) {
    const Eigen::Vector3d to((*spec.color_to)[0], (*spec.color_to)[1], (*spec.color_to)[2]);
    base += rng.Uniform() * (to - base);
  }
  if (spec.random_hue) {
    const Eigen::Vector3d hsv = RgbToHsv(base);
    base = HsvToRgb(rng.Uniform(0, 6), hsv.y(), hsv.z());
  }
  for (int c = 0; c < 3; ++c) {
    const double j = 1.0 + rng.Uniform(-mc.color_jitter, mc.color_jitter);
    m.color_a[c] = static_cast<float>(std::clamp(base[c] * j, 0.0, 1.0));
  }
  m.roughness_a = static_cast<float>(mc.object_roughness.Sample(rng));
  m.specular = static_cast<float>(mc.object_specular.Sample(rng));
  m.metallic = static_cast<float>(mc.object_metallic.Sample(rng));
  return m;
}

}  // namespace

TextureLibrary::TextureLibrary(const std::filesystem::path& folder)
    : assets_(FindTextureAssets(folder)) {}

const TextureSet& TextureLibrary::Get(std::size_t index) {
  auto it = loaded_.find(index);
  if (it == loaded_.end()) {
    it = loaded_.emplace(index, std::make_unique<TextureSet>(LoadTextureSet(assets_.at(index))))
             .first;
  }
  return *it->second;
}

RandomizedScene RandomizeScene(const scene::SceneRecord& record, const RenderSetup& setup,
                               TextureLibrary* textures, Rng& rng,
                               const std::vector<const ObjectLook*>& looks) {
  RandomizedScene out;
  RenderScene& s = out.scene;
  s.room_half_extent_m = static_cast<float>(record.room.half_extent_m);
  s.room_wall_height_m = static_cast<float>(record.room.wall_height_m);
  const MaterialsConfig& mc = setup.materials;

  // Room: floor and walls share one material.
  const bool use_texture =
      textures && textures->size() > 0 && rng.Uniform() < mc.texture_probability;
  if (use_texture) {
    const auto k = static_cast<std::size_t>(
        rng.UniformInt(0, static_cast<std::int64_t>(textures->size()) - 1));
    SurfaceMaterial m;
    m.pattern = Pattern::kTexture;
    m.texture = &textures->Get(k);
    m.scale_m = static_cast<float>(mc.texture_scale_m.Sample(rng));
    m.specular = 0.5f;
    s.room_material = m;
    out.room_material = m.texture->name;
  } else {
    const auto k = static_cast<std::size_t>(
        rng.UniformInt(0, static_cast<std::int64_t>(mc.families.size()) - 1));
    s.room_material = RandomProcedural(ParsePattern(mc.families[k]), rng);
    out.room_material = mc.families[k];
  }

  // Objects: the file's look with a jitter (or, by chance, a random flat one), or the class
  // colour with a jitter, random roughness, specular and metallic per instance.
  std::vector<Eigen::Vector3d> positions;
  for (std::size_t i = 0; i < record.instances.size(); ++i) {
    const auto& inst = record.instances[i];
    const auto& spec = record.objects.at(static_cast<std::size_t>(inst.object));
    SurfaceMaterial m;
    const auto object = static_cast<std::size_t>(inst.object);
    if (object < looks.size() && looks[object]) {
      // The file's look, varied; specular as the other objects'. Draws only for these objects,
      // so scenes without them keep their bytes.
      m.look = looks[object];
      const auto jitter = [&](double j) { return static_cast<float>(1 + rng.Uniform(-j, j)); };
      m.jitter.hue_shift =
          static_cast<float>(6 * rng.Uniform(-mc.file_hue_jitter, mc.file_hue_jitter));
      m.jitter.saturation_scale = jitter(mc.file_saturation_jitter);
      m.jitter.value_scale = jitter(mc.file_value_jitter);
      m.jitter.roughness_scale = jitter(mc.file_roughness_jitter);
      if (mc.file_metallic_jitter > 0)
        m.jitter.metallic_offset =
            static_cast<float>(rng.Uniform(-mc.file_metallic_jitter, mc.file_metallic_jitter));
      m.specular = static_cast<float>(mc.object_specular.Sample(rng));
      if (mc.file_replace_probability > 0 && rng.Uniform() < mc.file_replace_probability) {
        const auto k = static_cast<std::size_t>(
            rng.UniformInt(0, static_cast<std::int64_t>(mc.families.size()) - 1));
        m = RandomProcedural(ParsePattern(mc.families[k]), rng);
        m.pattern = Pattern::kConstant;
      }
    } else {
      m = ColorMaterial(spec, mc, rng);
    }
    if (inst.left_room) continue;
    RenderInstance ri;
    ri.mesh = inst.object;
    ri.world_from_object = inst.world_from_object;
    ri.material = m;
    s.instances.push_back(ri);
    positions.push_back(inst.world_from_object.translation());
  }

  // Point of interest: the instance nearest the mean of a few random ones.
  if (!positions.empty()) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    const int k = std::min<int>(setup.camera.poi_instances, static_cast<int>(positions.size()));
    for (int i = 0; i < k; ++i) {
      mean += positions[static_cast<std::size_t>(
          rng.UniformInt(0, static_cast<std::int64_t>(positions.size()) - 1))];
    }
    mean /= k;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& p : positions) {
      if ((p - mean).norm() < best) {
        best = (p - mean).norm();
        out.point_of_interest = p;
      }
    }
  }

  // Lights.
  const LightsConfig& lc = setup.lights;
  Lights& l = s.lights;
  const float strength = static_cast<float>(lc.ceiling_strength.Sample(rng));
  l.ceiling_radiance = strength * DrawColor(lc.ceiling_color, rng);
  l.ceiling_height_m = static_cast<float>(record.room.light_height_m);
  l.ceiling_half_extent_m = static_cast<float>(lc.ceiling_half_extent_m);
  const double power = lc.point_power_w.Sample(rng);
  const Eigen::Vector3f color = DrawColor(lc.point_color, rng);
  l.point_intensity = static_cast<float>(power / (4 * std::numbers::pi * std::numbers::pi)) * color;
  l.point_radius_m = static_cast<float>(lc.point_radius_m);
  const double r = lc.point_distance_m.Sample(rng);
  const double elev = Deg(lc.point_elevation_deg.Sample(rng));
  const double azim = rng.Uniform(0, 2 * std::numbers::pi);
  l.point_position =
      (out.point_of_interest + r * Eigen::Vector3d(std::cos(elev) * std::cos(azim),
                                                   std::cos(elev) * std::sin(azim), std::sin(elev)))
          .cast<float>();
  l.background = Eigen::Vector3f::Constant(static_cast<float>(lc.background));
  return out;
}

Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double inplane_rad) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(z.dot(up)) > 0.999) up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d x = z.cross(up).normalized();
  Eigen::Vector3d y = z.cross(x);
  const double c = std::cos(inplane_rad), s = std::sin(inplane_rad);
  const Eigen::Vector3d xr = c * x + s * y, yr = -s * x + c * y;
  Pose p = Pose::Identity();
  p.linear().col(0) = xr;
  p.linear().col(1) = yr;
  p.linear().col(2) = z;
  p.translation() = eye;
  return p;
}

View SampleView(const PathTracer& tracer, const RandomizedScene& scene, const CameraConfig& camera,
                const CameraIntrinsics& intrinsics, Rng& rng) {
  // Visibility is judged on a quarter-resolution id render.
  const int small_w = std::max(8, intrinsics.width / 4),
            small_h = std::max(6, intrinsics.height / 4);
  const CameraIntrinsics small = intrinsics.Resized(small_w, small_h);
  const double pixel_ratio = static_cast<double>(small_w) * small_h /
                             (static_cast<double>(intrinsics.width) * intrinsics.height);
  const int min_pixels =
      std::max(1, static_cast<int>(std::lround(camera.min_visible_pixels * pixel_ratio)));
  int too_close = 0, too_few = 0, best_visible = 0;
  for (int attempt = 1; attempt <= camera.max_tries; ++attempt) {
    const double r = camera.radius_m.Sample(rng);
    const double elev = Deg(camera.elevation_deg.Sample(rng));
    const double azim = rng.Uniform(0, 2 * std::numbers::pi);
    const double inplane = Deg(camera.inplane_rot_deg.Sample(rng));
    const Eigen::Vector3d eye =
        scene.point_of_interest + r * Eigen::Vector3d(std::cos(elev) * std::cos(azim),
                                                      std::cos(elev) * std::sin(azim),
                                                      std::sin(elev));
    const Pose world_from_camera = LookAt(eye, scene.point_of_interest, inplane);
    // Too close: anything nearer than min_distance_m on a 10 x 10 grid of rays.
    bool close = false;
    const Eigen::Matrix3d rot = world_from_camera.linear();
    for (int gy = 0; gy < 10 && !close; ++gy) {
      for (int gx = 0; gx < 10 && !close; ++gx) {
        const double u = (gx + 0.5) / 10 * intrinsics.width - 0.5;
        const double v = (gy + 0.5) / 10 * intrinsics.height - 0.5;
        const Eigen::Vector3d d = rot * intrinsics.Unproject(u, v, 1.0);
        close = tracer.Distance(eye.cast<float>(), d.normalized().cast<float>()) <
                camera.min_distance_m;
      }
    }
    if (close) {
      ++too_close;
      continue;
    }
    const RenderResult ids = tracer.RenderIds(small, world_from_camera, 1);
    std::vector<int> counts(scene.scene.instances.size() + 1, 0);
    for (std::size_t i = 0; i < ids.instance.size(); ++i) ++counts[ids.instance.data()[i]];
    int visible = 0;
    for (std::size_t k = 1; k < counts.size(); ++k) visible += counts[k] >= min_pixels;
    best_visible = std::max(best_visible, visible);
    if (visible < camera.min_visible_instances) {
      ++too_few;
      continue;
    }
    return {world_from_camera, attempt, visible};
  }
  throw Error(fmt::format(
      "no camera view found after {} tries: {} had something closer than {} m, {} saw fewer than "
      "{} instances with {} or more pixels (best: {} of {}); lower "
      "camera.min_visible_instances or widen camera.radius_m",
      camera.max_tries, too_close, camera.min_distance_m, too_few, camera.min_visible_instances,
      camera.min_visible_pixels, best_visible, scene.scene.instances.size()));
}

}  // namespace cad2skill::render
