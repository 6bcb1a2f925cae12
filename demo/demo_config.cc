#include "demo/demo_config.h"

#include <fmt/format.h>

#include "core/io.h"

namespace cad2skill::demo {
namespace {

void ReadColor(ConfigNode& n, std::string_view key, Eigen::Vector3f* c, Range range) {
  std::vector<double> x = {c->x(), c->y(), c->z()};
  n.Read(key, &x, 3, range);
  *c = Eigen::Vector3d(x[0], x[1], x[2]).cast<float>();
}

// Only the simulation rate and contact parameters matter here (no drop).
void ReadPhysics(ConfigNode& root, physics_drop::DropConfig* physics) {
  auto n = root.Map("physics");
  n.Read("step_hz", &physics->step_hz, Range::Closed(60, 10000));
  n.Read("solver_iterations", &physics->solver_iterations, Range::Closed(1, 1000));
  n.Read("friction", &physics->friction, Range::NonNegative());
  n.Read("damping", &physics->linear_damping, Range::Closed(0, 1));
  physics->angular_damping = physics->linear_damping;
  n.Finish();
}

void ReadTask(ConfigNode& root, const std::vector<std::string>& names, TaskConfig* task) {
  auto n = root.Map("task");
  TaskConfig& t = *task;
  n.Read("source_box", &t.source_box, names);
  n.Read("target_box", &t.target_box, names);
  n.Read("pieces", &t.pieces, names);
  n.Read("source_position", &t.source_position);
  n.Read("target_position", &t.target_position);
  n.Read("source_yaw_deg", &t.source_yaw_deg, Range::Closed(-360, 360));
  n.Read("target_yaw_deg", &t.target_yaw_deg, Range::Closed(-360, 360));
  n.Read("piece_yaw_deg", &t.piece_yaw_deg, Range::Closed(-180, 180));
  n.Read("clearance_m", &t.clearance_m, Range::NonNegative());
  n.Read("lead_in_s", &t.lead_in_s, Range::NonNegative());
  n.Read("lead_out_s", &t.lead_out_s, Range::NonNegative());
  n.Read("fps", &t.fps, Range::Closed(1, 1000));
  n.Read("settle_s", &t.settle_s, Range::Closed(0.1, 10));
  if (t.source_box == t.target_box) n.Fail("target_box", "must differ from source_box");
  for (std::size_t i = 0; i < t.pieces.size(); ++i) {
    if (t.pieces[i] == t.source_box || t.pieces[i] == t.target_box)
      n.Fail("pieces", fmt::format("'{}' is a box, not a piece", t.pieces[i]));
    for (std::size_t j = 0; j < i; ++j)
      if (t.pieces[i] == t.pieces[j])
        n.Fail("pieces", fmt::format("'{}' is listed twice", t.pieces[i]));
  }
  n.Finish();
}

void ReadHand(ConfigNode& root, HandConfig* hand) {
  auto n = root.Map("hand");
  HandConfig& h = *hand;
  std::vector<double> col(h.color.begin(), h.color.end());
  n.Read("color", &col, 3, Range::Closed(0, 1));
  h.color = {col[0], col[1], col[2]};
  n.Read("roughness", &h.roughness, Range::Closed(0, 1));
  n.Read("specular", &h.specular, Range::Closed(0, 1));
  n.Read("home", &h.home);
  n.Read("yaw_deg", &h.yaw_deg, Range::Closed(-360, 360));
  n.Read("yaw_jitter_deg", &h.yaw_jitter_deg, Range::Closed(-90, 90));
  n.Read("speed_mps", &h.speed_mps, Range::Closed(0.01, 5));
  n.Read("vertical_speed_factor", &h.vertical_speed_factor, Range::Closed(0.05, 2));
  n.Read("hover_m", &h.hover_m, Range::Closed(0.01, 1));
  n.Read("lift_m", &h.lift_m, Range::Closed(0.01, 1));
  n.Read("grasp_s", &h.grasp_s, Range::Closed(0.05, 10));
  n.Read("release_s", &h.release_s, Range::Closed(0.05, 10));
  n.Read("pause_s", &h.pause_s, Range::Closed(0, 10));
  n.Read("forearm", &h.forearm);
  n.Read("forearm_length_m", &h.forearm_length_m, Range::Closed(0.05, 3));
  n.Read("forearm_width_m", &h.forearm_width_m, Range::Closed(0.01, 0.3));
  n.Read("forearm_pitch_deg", &h.forearm_pitch_deg, Range::Closed(-80, 80));
  std::vector<double> sleeve(h.sleeve_color.begin(), h.sleeve_color.end());
  n.Read("sleeve_color", &sleeve, 3, Range::Closed(0, 1));
  h.sleeve_color = {sleeve[0], sleeve[1], sleeve[2]};
  n.Read("random_colors", &h.random_colors);
  n.Finish();
}

void ReadCamera(ConfigNode& root, CameraSetup* camera) {
  auto n = root.Map("camera");
  CameraSetup& cam = *camera;
  std::vector<std::string> presets = CameraPresets();
  presets.push_back("custom");
  n.Read("preset", &cam.preset, presets);
  n.Read("position", &cam.position);
  n.Read("look_at", &cam.look_at);
  n.Read("inplane_deg", &cam.inplane_deg, Range::Closed(-180, 180));
  // RealSense D435-like colour stream at 1280 x 720 (about 69 x 43 degrees).
  cam.intrinsics = {1280, 720, 910.0, 910.0, 639.5, 359.5};
  std::filesystem::path json;
  n.ReadPath("intrinsics_json", &json);
  if (!json.empty()) cam.intrinsics = ReadIntrinsicsJson(json);
  n.Read("width", &cam.intrinsics.width, Range::Closed(16, 8192));
  n.Read("height", &cam.intrinsics.height, Range::Closed(16, 8192));
  n.Read("fx", &cam.intrinsics.fx, Range::Positive());
  n.Read("fy", &cam.intrinsics.fy, Range::Positive());
  n.Read("cx", &cam.intrinsics.cx);
  n.Read("cy", &cam.intrinsics.cy);
  if (cam.preset == "custom" && (cam.position - cam.look_at).norm() < 1e-6)
    n.Fail("position", "preset custom needs position and look_at apart");
  n.Finish();
}

void ReadLook(ConfigNode& root, SceneLookConfig* look) {
  auto n = root.Map("look");
  SceneLookConfig& l = *look;
  l.table.pattern = render::Pattern::kWood;
  l.table.color_a = {0.55f, 0.38f, 0.22f};
  l.table.color_b = {0.36f, 0.22f, 0.12f};
  l.table.scale_m = 0.15f;
  l.table.roughness_a = 0.55f;
  std::string pattern = "wood";
  n.Read("table_pattern", &pattern, render::ProceduralFamilyNames());
  l.table.pattern = render::ParsePattern(pattern);
  ReadColor(n, "table_color_a", &l.table.color_a, Range::Closed(0, 1));
  ReadColor(n, "table_color_b", &l.table.color_b, Range::Closed(0, 1));
  double scale = l.table.scale_m;
  n.Read("table_scale_m", &scale, Range::Positive());
  l.table.scale_m = static_cast<float>(scale);
  l.table.roughness_b = l.table.roughness_a;
  ReadColor(n, "ceiling_radiance", &l.ceiling_radiance, Range::NonNegative());
  n.Read("ceiling_half_extent_m", &l.ceiling_half_extent_m, Range::Positive());
  n.Read("point_position", &l.point_position);
  n.Read("point_power_w", &l.point_power_w, Range::NonNegative());
  n.Read("object_roughness", &l.object_roughness, Range::Closed(0, 1));
  n.Read("object_specular", &l.object_specular, Range::Closed(0, 1));
  n.Read("exposure", &l.exposure, Range::Positive());
  n.Read("shadows", &l.shadows);
  n.Read("ambient", &l.ambient, Range::Closed(0, 10));
  n.Read("renderer", &l.renderer, {"raster", "pathtrace"});
  n.Read("spp", &l.spp, Range::Closed(1, 65536));
  n.Read("motion_blur", &l.motion_blur);
  n.Read("motion_blur_samples", &l.motion_blur_samples, Range::Closed(2, 64));
  n.Read("exposure_time_s", &l.exposure_time_s, Range::Closed(0, 1));
  n.Finish();
}

void ReadSensor(ConfigNode& root, SensorConfig* sensor) {
  auto n = root.Map("sensor");
  SensorConfig& s = *sensor;
  n.Read("depth_scale", &s.depth_scale, Range::Closed(1e-6, 1));
  n.Read("min_range_m", &s.min_range_m, Range::NonNegative());
  n.Read("max_range_m", &s.max_range_m, Range::Positive());
  n.Read("noise", &s.noise);
  n.Read("noise_sigma_m", &s.noise_sigma_m, Range::NonNegative());
  n.Read("noise_sigma_per_m2", &s.noise_sigma_per_m2, Range::NonNegative());
  n.Read("edges", &s.edges);
  n.Read("edge_step_m", &s.edge_step_m, Range::Positive());
  n.Read("edge_radius_px", &s.edge_radius_px, Range::Closed(0, 50));
  n.Read("edge_probability", &s.edge_probability, Range::Closed(0, 1));
  n.Read("dark", &s.dark);
  n.Read("dark_luminance", &s.dark_luminance, Range::Closed(0, 1));
  n.Read("dark_probability", &s.dark_probability, Range::Closed(0, 1));
  n.Read("specular", &s.specular);
  n.Read("specular_threshold", &s.specular_threshold, Range::Positive());
  n.Read("specular_probability", &s.specular_probability, Range::Closed(0, 1));
  n.Read("motion", &s.motion);
  n.Read("motion_start_radps", &s.motion_start_radps, Range::NonNegative());
  n.Read("motion_full_radps", &s.motion_full_radps, Range::Positive());
  if (s.max_range_m <= s.min_range_m) n.Fail("max_range_m", "must exceed min_range_m");
  if (s.motion_full_radps <= s.motion_start_radps)
    n.Fail("motion_full_radps", "must exceed motion_start_radps");
  n.Finish();
}

void ReadTruth(ConfigNode& root, TruthConfig* truth) {
  auto n = root.Map("truth");
  n.Read("instance_masks", &truth->instance_masks);
  n.Read("min_label_pixels", &truth->min_label_pixels, Range::Closed(1, 1000000));
  n.Finish();
}

DemoConfig Read(ConfigDocument doc) {
  DemoConfig c;
  ConfigNode root = doc.Root();
  root.Read("seed", &c.seed);
  c.scene = scene::ReadSceneSpec(root, /*check_mesh_files=*/true);
  ReadPhysics(root, &c.physics);
  std::vector<std::string> names;
  for (const auto& o : c.scene.objects) names.push_back(o.name);
  ReadTask(root, names, &c.task);
  ReadHand(root, &c.hand);
  ReadCamera(root, &c.camera);
  ReadLook(root, &c.look);
  ReadSensor(root, &c.sensor);
  ReadTruth(root, &c.truth);
  root.Finish();
  doc.ThrowIfErrors();
  c.source = doc.name();
  c.resolved_yaml = doc.ResolvedYaml();
  c.hash = HashHex(c.resolved_yaml);
  return c;
}

}  // namespace

const std::vector<std::string>& CameraPresets() {
  static const std::vector<std::string> kPresets = {"front", "high", "left", "right", "side"};
  return kPresets;
}

DemoConfig LoadDemoConfig(const std::filesystem::path& file,
                          const std::vector<std::string>& overrides) {
  return Read(ConfigDocument::LoadFile(file, overrides));
}

DemoConfig LoadDemoConfigString(const std::string& text, const std::string& name,
                                const std::vector<std::string>& overrides) {
  return Read(ConfigDocument::LoadString(text, name, overrides));
}

}  // namespace cad2skill::demo
