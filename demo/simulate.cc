#include "demo/simulate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <thread>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "annotate/obb.h"
#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/rng.h"
#include "core/timer.h"
#include "core/yaml_text.h"
#include "demo/sensor.h"
#include "demo/timeline.h"
#include "physics_drop/drop.h"
#include "recording/recording.h"
#include "render/bsdf.h"
#include "render/denoise.h"
#include "render/image_io.h"
#include "render/object_look.h"
#include "render/path_tracer.h"
#include "render/rasterizer.h"
#include "render/renderer.h"

namespace cad2skill::demo {
namespace fs = std::filesystem;
namespace {

using Clock = SteadyClock;

Pose Interpolate(const Pose& a, const Pose& b, double w) {
  Pose p = Pose::Identity();
  p.translation() = (1 - w) * a.translation() + w * b.translation();
  p.linear() =
      Eigen::Quaterniond(a.linear()).slerp(w, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return p;
}

nlohmann::ordered_json PoseJson(const Pose& p) {
  nlohmann::ordered_json m = nlohmann::ordered_json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int c = 0; c < 4; ++c) row.push_back(p.matrix()(r, c));
    m.push_back(row);
  }
  return m;
}

nlohmann::ordered_json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The scene of one frame: instances in timeline order, then the hand when present.
struct FramePoses {
  std::vector<Pose> instances;
  bool hand = false;
  Pose world_from_hand = Pose::Identity();
};

FramePoses PosesAt(const Timeline& tl, double frame) {
  const int f0 = std::clamp(static_cast<int>(std::floor(frame)), 0, tl.frames - 1);
  const int f1 = std::min(f0 + 1, tl.frames - 1);
  const double w = std::clamp(frame - f0, 0.0, 1.0);
  FramePoses fp;
  for (std::size_t k = 0; k < tl.instance_object.size(); ++k)
    fp.instances.push_back(Interpolate(tl.world_from_instance[static_cast<std::size_t>(f0)][k],
                                       tl.world_from_instance[static_cast<std::size_t>(f1)][k], w));
  fp.hand = tl.hand_present[static_cast<std::size_t>(f0)];
  fp.world_from_hand = tl.hand_present[static_cast<std::size_t>(f1)]
                           ? Interpolate(tl.world_from_hand[static_cast<std::size_t>(f0)],
                                         tl.world_from_hand[static_cast<std::size_t>(f1)], w)
                           : tl.world_from_hand[static_cast<std::size_t>(f0)];
  return fp;
}

// The run's identity: resolved config, seed, image size and renderer. A record of another
// demonstration in `out` is refused; otherwise the record and the resolved config are written.
void CheckAndWriteRunRecord(const DemoConfig& config, const Timeline& tl,
                            const CameraIntrinsics& cam, const std::string& renderer,
                            const fs::path& out) {
  const std::string run_key = HashHex(
      fmt::format("{}|{}|{}x{}|{}", config.hash, config.seed, cam.width, cam.height, renderer));
  const fs::path record = out / "demo.json";
  if (fs::exists(record)) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(ReadFile(record));
      if (!j.is_object() || !j.value("run_key", nlohmann::json("")).is_string())
        throw std::runtime_error("not an object with a string run_key");
    } catch (const std::exception& e) {
      throw Error(fmt::format("{}: not a demonstration record ({}); is --out another folder?",
                              record.string(), e.what()));
    }
    if (j.value("run_key", "") != run_key)
      throw Error(
          fmt::format("{}: holds a demonstration from another config, seed or size; "
                      "choose another --out or delete it",
                      out.string()));
  }
  fs::create_directories(out / "truth" / "labels");
  if (config.truth.instance_masks) fs::create_directories(out / "truth" / "instance");
  fs::create_directories(out / "truth" / "visibility");
  WriteFileAtomic(out / "config.resolved.yaml", config.resolved_yaml);
  nlohmann::ordered_json meta;
  meta["tool"] = "cad2skill";
  meta["command"] = "simulate-demo";
  meta["config"] = config.source;
  meta["seed"] = config.seed;
  meta["run_key"] = run_key;
  meta["frames"] = tl.frames;
  meta["fps"] = tl.fps;
  meta["width"] = cam.width;
  meta["height"] = cam.height;
  WriteFileAtomic(record, meta.dump(2) + "\n");
}

// The two scenes the renderer switches between (without and with the hand and its sleeve) and
// each instance's base-colour luminance for the depth sensor (index 0: the table).
struct DemoScenes {
  render::RenderScene without_hand, with_hand;
  std::vector<float> luminance;
};

// The look's mean base colour: its first material's factor times the texture's 1 x 1 level.
Eigen::Vector3f MeanBaseColor(const render::ObjectLook& look) {
  if (look.parts.empty()) return Eigen::Vector3f::Ones();
  const render::PartMaterial& p = look.parts.front();
  if (!p.base_color_map) return p.base_color;
  const render::Texture& t = *p.base_color_map;
  const int top = t.levels() - 1;
  Eigen::Vector3f m = Eigen::Vector3f::Constant(t.Texel(top, 0, 0, 0));
  for (int c = 1; c < std::min(3, t.channels()); ++c) m[c] = t.Texel(top, 0, 0, c);
  return p.base_color.cwiseProduct(m);
}

// `looks`: per object, the file's look or null (render::LoadObjectLooks).
DemoScenes MakeDemoScenes(const DemoConfig& config, const std::vector<scene::LoadedObject>& objects,
                          const std::vector<const render::ObjectLook*>& looks, const Timeline& tl,
                          const HandColors& colors) {
  const HandConfig& hc = config.hand;
  const SceneLookConfig& look = config.look;
  DemoScenes s;
  render::RenderScene& scene = s.without_hand;
  scene.room = true;
  scene.room_half_extent_m = static_cast<float>(config.scene.room.half_extent_m);
  scene.room_wall_height_m = static_cast<float>(config.scene.room.wall_height_m);
  scene.room_material = look.table;
  scene.lights.ceiling_radiance = look.ceiling_radiance;
  scene.lights.ceiling_height_m = static_cast<float>(config.scene.room.light_height_m);
  scene.lights.ceiling_half_extent_m = static_cast<float>(look.ceiling_half_extent_m);
  scene.lights.point_position = look.point_position.cast<float>();
  scene.lights.point_intensity = Eigen::Vector3f::Constant(
      static_cast<float>(look.point_power_w / (4 * std::numbers::pi * std::numbers::pi)));
  for (std::size_t k = 0; k < tl.instance_object.size(); ++k) {
    render::RenderInstance ri;
    ri.mesh = tl.instance_object[k];
    const auto& c = objects[static_cast<std::size_t>(ri.mesh)].spec.color;
    ri.material.color_a = Eigen::Vector3d(c[0], c[1], c[2]).cast<float>();
    ri.material.roughness_a = static_cast<float>(look.object_roughness);
    ri.material.specular = static_cast<float>(look.object_specular);
    if (const render::ObjectLook* file = looks[static_cast<std::size_t>(ri.mesh)]) {
      ri.material.look = file;
      ri.material.color_a = MeanBaseColor(*file);  // the depth sensor's luminance
    }
    scene.instances.push_back(ri);
  }
  s.with_hand = scene;
  render::RenderInstance ri;
  ri.mesh = static_cast<int>(objects.size());
  ri.material.color_a = colors.skin.cast<float>();
  ri.material.roughness_a = static_cast<float>(hc.roughness);
  ri.material.specular = static_cast<float>(hc.specular);
  s.with_hand.instances.push_back(ri);
  if (hc.forearm) {  // the sleeve: cloth, rough, little specular
    ri.mesh = static_cast<int>(objects.size()) + 1;
    ri.material.color_a = colors.sleeve.cast<float>();
    ri.material.roughness_a = 0.9f;
    ri.material.specular = 0.1f;
    s.with_hand.instances.push_back(ri);
  }
  s.luminance = {render::Luminance(0.5f * (look.table.color_a + look.table.color_b))};
  for (const auto& inst : s.with_hand.instances)
    s.luminance.push_back(render::Luminance(inst.material.color_a));
  return s;
}

// What every frame's sensor, labels and files need, fixed for the run.
struct FrameContext {
  const DemoConfig& config;
  const Timeline& tl;
  CameraIntrinsics cam;
  Pose camera_from_world;
  std::size_t hand_instance;  // the hand's instance; hand_instance + 1 is the forearm
  int hand_class;
  int min_pixels;  // a label needs this many visible pixels
  std::vector<float> luminance;
  fs::path out;
};

struct FrameStats {
  double seconds_sensor = 0, seconds_write = 0;
  long long hand_px = 0, hand_valid = 0, obj_px = 0, obj_valid = 0;
};

// Image-plane angular speed (rad/s) of every surface point that moves (hand, forearm and carried
// pieces) at frame `f`, for the depth sensor's motion dropout.
Image<float> ImageSpeed(const FrameContext& c, int f, const render::RenderResult& r) {
  const Timeline& tl = c.tl;
  const std::size_t hand = c.hand_instance;
  const FramePoses now = PosesAt(tl, f), before = PosesAt(tl, std::max(0, f - 1));
  Image<float> speed(c.cam.width, c.cam.height, 1, 0.f);
  // The forearm (instance hand + 1) moves with the hand.
  std::vector<Pose> motion(hand + 2, Pose::Identity());  // before_from_now, camera
  std::vector<bool> moving(hand + 2, false);
  for (std::size_t k = 0; k <= hand; ++k) {
    if (k == hand && !now.hand) continue;
    const Pose& wn = k == hand ? now.world_from_hand : now.instances[k];
    const Pose& wb = k == hand ? (before.hand ? before.world_from_hand : wn) : before.instances[k];
    if ((wn.matrix() - wb.matrix()).cwiseAbs().maxCoeff() < 1e-9) continue;
    moving[k] = true;
    motion[k] = c.camera_from_world * wb * wn.inverse() * tl.world_from_camera;
  }
  moving[hand + 1] = moving[hand];
  motion[hand + 1] = motion[hand];
  for (int y = 0; y < c.cam.height; ++y) {
    for (int x = 0; x < c.cam.width; ++x) {
      const int id = r.instance.at(x, y);
      if (id == 0 || !moving[static_cast<std::size_t>(id - 1)]) continue;
      const Eigen::Vector3d p = c.cam.Unproject(x, y, r.depth.at(x, y));
      const Eigen::Vector3d q = motion[static_cast<std::size_t>(id - 1)] * p;
      if (q.z() <= 0) continue;
      const double du = p.x() / p.z() - q.x() / q.z(), dv = p.y() / p.z() - q.y() / q.z();
      speed.at(x, y) = static_cast<float>(std::hypot(du, dv) * tl.fps);
    }
  }
  return speed;
}

// Sensor, labels and files of one rendered frame (colour last: it marks the frame done).
FrameStats WriteFrame(const FrameContext& c, recording::RecordingWriter& writer, int f,
                      const render::RenderResult& r, const Image<float>& color,
                      const std::vector<int>& amodal_px) {
  const Timeline& tl = c.tl;
  const CameraIntrinsics& cam = c.cam;
  const std::size_t hand = c.hand_instance;
  FrameStats stats;
  const std::string name = recording::FrameName(f);
  auto tp = Clock::now();
  const Image<float> speed = ImageSpeed(c, f, r);
  // Base-colour luminance from each pixel's instance (the table: its pattern's mean).
  Image<float> albedo(cam.width, cam.height, 1);
  for (std::size_t i = 0; i < albedo.size(); ++i)
    albedo.data()[i] = c.luminance[r.instance.data()[i]];
  Rng sensor_rng(DeriveSeed(c.config.seed, RngStream::kDemo, {2, static_cast<std::uint64_t>(f)}));
  const Image<std::uint16_t> depth = SimulateDepth(
      c.config.sensor, {&r.depth, &albedo, r.specular.size() ? &r.specular : nullptr, &speed},
      sensor_rng);
  stats.seconds_sensor = SecondsSince(tp);

  tp = Clock::now();
  Image<std::uint8_t> rgb(cam.width, cam.height, 3);
  const auto exposure = static_cast<float>(c.config.look.exposure);
  render::DisplayBytes({color.data(), color.size()}, exposure, {rgb.data(), rgb.size()});
  // Labels of every instance seen by at least min_pixels, and the depth statistics.
  std::vector<int> pixels(hand + 3, 0), valid(hand + 3, 0);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const int id = r.instance.at(x, y);
      ++pixels[static_cast<std::size_t>(id)];
      valid[static_cast<std::size_t>(id)] += depth.at(x, y) > 0;
    }
  }
  std::string labels;
  const auto boxes = annotate::IdOrientedBoxes(r.instance, static_cast<std::uint16_t>(hand + 1));
  for (std::size_t k = 0; k <= hand; ++k) {
    if (pixels[k + 1] < c.min_pixels) continue;
    const auto& box = boxes[k];
    if (!box) continue;
    const int cls = k == hand ? c.hand_class : tl.instance_object[k];
    labels += annotate::YoloObbLine(cls, *box, cam.width, cam.height) + "\n";
    (k == hand ? stats.hand_px : stats.obj_px) += pixels[k + 1];
    (k == hand ? stats.hand_valid : stats.obj_valid) += valid[k + 1];
  }
  if (c.config.truth.instance_masks)
    render::WriteU16(r.instance, c.out / "truth" / "instance" / (name + ".png"));
  // Per piece: pixels seen and pixels it would cover with nothing in front (its visibility).
  std::string vis = "instance,name,visible_px,amodal_px\n";
  for (std::size_t i = 0; i < tl.pieces.size(); ++i) {
    const auto k = static_cast<std::size_t>(tl.pieces[i].instance);
    vis += fmt::format("{},{},{},{}\n", k, tl.pieces[i].name, pixels[k + 1], amodal_px[i]);
  }
  WriteFileAtomic(c.out / "truth" / "visibility" / (name + ".csv"), vis);
  WriteFileAtomic(c.out / "truth" / "labels" / (name + ".txt"), labels);
  writer.WriteFrame(f, rgb, depth);
  stats.seconds_write = SecondsSince(tp);
  return stats;
}

// The recording's ground truth: hand and object trajectories in the camera frame, the task's
// events, the camera and the class names (the same bytes from every process and resumed run).
void WriteTruth(const DemoConfig& config, const Timeline& tl, const CameraIntrinsics& cam,
                const std::vector<std::string>& names, const HandColors& colors,
                const fs::path& out) {
  const Pose camera_from_world = tl.world_from_camera.inverse();
  std::string hand_csv = "frame,time_s,present,x,y,z\n";
  std::string obj_csv = "frame,time_s,instance,name,x,y,z,qw,qx,qy,qz\n";
  for (int f = 0; f < tl.frames; ++f) {
    const auto fi = static_cast<std::size_t>(f);
    if (tl.hand_present[fi]) {
      const Eigen::Vector3d h = camera_from_world * tl.world_from_hand[fi].translation();
      hand_csv +=
          fmt::format("{},{:.6f},1,{:.6f},{:.6f},{:.6f}\n", f, tl.Time(f), h.x(), h.y(), h.z());
    } else {
      hand_csv += fmt::format("{},{:.6f},0,,,\n", f, tl.Time(f));
    }
    for (std::size_t k = 0; k < tl.instance_object.size(); ++k) {
      const Pose c = camera_from_world * tl.world_from_instance[fi][k];
      const Eigen::Quaterniond q(c.linear());
      obj_csv += fmt::format(
          "{},{:.6f},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", f, tl.Time(f), k,
          names[static_cast<std::size_t>(tl.instance_object[k])], c.translation().x(),
          c.translation().y(), c.translation().z(), q.w(), q.x(), q.y(), q.z());
    }
  }
  WriteFileAtomic(out / "truth" / "hand.csv", hand_csv);
  WriteFileAtomic(out / "truth" / "objects.csv", obj_csv);
  nlohmann::ordered_json events;
  events["fps"] = tl.fps;
  events["frames"] = tl.frames;
  events["order"] = config.task.pieces;
  events["pieces"] = nlohmann::ordered_json::array();
  for (const auto& p : tl.pieces) {
    events["pieces"].push_back(
        {{"name", p.name},
         {"instance", p.instance},
         {"grasp_frame", p.grasp_frame},
         {"release_frame", p.release_frame},
         {"settled_frame", p.settled_frame},
         {"grasp_position_camera", Vec(camera_from_world * p.grasp_position)},
         {"release_position_camera", Vec(camera_from_world * p.release_position)},
         {"grasp_position_world", Vec(p.grasp_position)},
         {"release_position_world", Vec(p.release_position)}});
  }
  WriteFileAtomic(out / "truth" / "events.json", events.dump(2) + "\n");
  nlohmann::ordered_json camera;
  camera["preset"] = tl.camera_preset;
  camera["world_from_camera"] = PoseJson(tl.world_from_camera);
  camera["hand_home_world"] = Vec(tl.hand_home);
  camera["skin_color"] = Vec(colors.skin);
  camera["sleeve_color"] = Vec(colors.sleeve);
  camera["width"] = cam.width;
  camera["height"] = cam.height;
  camera["fx"] = cam.fx;
  camera["fy"] = cam.fy;
  camera["ppx"] = cam.cx;
  camera["ppy"] = cam.cy;
  WriteFileAtomic(out / "truth" / "camera.json", camera.dump(2) + "\n");
  std::string yaml =
      "# Classes of truth/labels (YOLO-OBB). Validate a detector with\n"
      "# cad2skill val --model M.onnx --images color --labels truth/labels\n" +
      YamlNamesMap(names);
  WriteFileAtomic(out / "truth" / "data.yaml", yaml);
}

// Draws frame `frame` (fractional for motion blur) with the renderer: the scene with or without
// the hand, every instance at its pose of that moment, denoised when the renderer is noisy.
class FrameDrawer {
 public:
  FrameDrawer(const DemoConfig& config, const Timeline& tl, const CameraIntrinsics& cam,
              const DemoScenes& scenes, render::Renderer& renderer)
      : config_(config), tl_(tl), cam_(cam), scenes_(scenes), renderer_(renderer) {
    renderer_.SetScene(scenes_.without_hand);
  }

  render::RenderResult Draw(double frame) {
    const FramePoses fp = PosesAt(tl_, frame);
    std::vector<Pose> poses = fp.instances;
    if (fp.hand) poses.push_back(fp.world_from_hand);
    if (fp.hand && config_.hand.forearm) poses.push_back(fp.world_from_hand);
    if (fp.hand != hand_in_scene_) {
      renderer_.SetScene(fp.hand ? scenes_.with_hand : scenes_.without_hand);
      hand_in_scene_ = fp.hand;
    }
    renderer_.SetInstancePoses(poses);
    render::RenderSettings settings;  // the path tracer's; the rasterizer has none
    settings.spp = config_.look.spp;
    settings.seed =
        DeriveSeed(config_.seed, RngStream::kDemo, {3, static_cast<std::uint64_t>(frame * 1000)});
    render::RenderResult pr = renderer_.Render(cam_, tl_.world_from_camera, settings);
    if (renderer_.noisy()) pr.color = render::Denoise(pr, render::DenoiseConfig{});
    return pr;
  }

  // Colour averaged over the exposure, centred on the frame time; leaves the frame's own poses
  // set.
  Image<float> MotionBlurred(int f) {
    const SceneLookConfig& look = config_.look;
    const int n = look.motion_blur_samples;
    Image<float> color(cam_.width, cam_.height, 3, 0.f);
    for (int s = 0; s < n; ++s) {
      const double offset = (static_cast<double>(s) + 0.5) / n - 0.5;
      const render::RenderResult sub = Draw(f + offset * look.exposure_time_s * tl_.fps);
      for (std::size_t i = 0; i < color.size(); ++i) color.data()[i] += sub.color.data()[i] / n;
    }
    Draw(f);
    return color;
  }

  // The pieces' amodal areas (pixels each would cover with nothing in front), rendered again
  // only when a piece has moved.
  std::vector<int> AmodalPixels(int f) {
    if (amodal_px_.empty()) {
      amodal_px_.assign(tl_.pieces.size(), -1);
      amodal_pose_.assign(tl_.pieces.size(), Pose::Identity());
    }
    const FramePoses fp = PosesAt(tl_, f);
    for (std::size_t i = 0; i < tl_.pieces.size(); ++i) {
      const int k = tl_.pieces[i].instance;
      const Pose& now = fp.instances[static_cast<std::size_t>(k)];
      if (amodal_px_[i] < 0 ||
          (now.matrix() - amodal_pose_[i].matrix()).cwiseAbs().maxCoeff() > 1e-9) {
        amodal_px_[i] = renderer_.AmodalPixelCount(k, cam_, tl_.world_from_camera);
        amodal_pose_[i] = now;
      }
    }
    return amodal_px_;
  }

 private:
  const DemoConfig& config_;
  const Timeline& tl_;
  CameraIntrinsics cam_;
  const DemoScenes& scenes_;
  render::Renderer& renderer_;
  bool hand_in_scene_ = false;
  std::vector<int> amodal_px_;
  std::vector<Pose> amodal_pose_;
};

// The demonstration's meshes: the objects', then the hand and its forearm.
struct DemoMeshes {
  DemoMeshes(const HandConfig& hc, const std::vector<scene::LoadedObject>& objects)
      : hand(MakeHandMesh()),
        arm(MakeForearmMesh(hc.forearm_length_m, hc.forearm_width_m,
                            hc.forearm_pitch_deg * std::numbers::pi / 180)) {
    for (const auto& o : objects) all.push_back(&o.mesh);
    all.push_back(&hand);
    all.push_back(&arm);
  }
  DemoMeshes(const DemoMeshes&) = delete;
  DemoMeshes& operator=(const DemoMeshes&) = delete;
  Mesh hand, arm;
  std::vector<const Mesh*> all;
};

// One job at a time on a second thread (the next waits for the last); a job's exception is
// rethrown by the next Start or Wait. Joins on destruction.
class BackgroundJob {
 public:
  BackgroundJob() = default;
  BackgroundJob(const BackgroundJob&) = delete;
  BackgroundJob& operator=(const BackgroundJob&) = delete;
  ~BackgroundJob() {
    if (thread_.joinable()) thread_.join();
  }
  void Wait() {
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }
  void Start(std::function<void()> job) {
    Wait();
    thread_ = std::thread([this, job = std::move(job)] {
      try {
        job();
      } catch (...) {
        error_ = std::current_exception();
      }
    });
  }

 private:
  std::thread thread_;
  std::exception_ptr error_;
};

}  // namespace

SimulateSummary SimulateDemo(const DemoConfig& config_in, const SimulateOptions& options) {
  DemoConfig config = config_in;
  if ((options.width > 0) != (options.height > 0))
    throw UsageError("--size needs both a width and a height (WxH)");
  if (options.width > 0)
    config.camera.intrinsics = config.camera.intrinsics.Resized(options.width, options.height);
  const CameraIntrinsics cam = config.camera.intrinsics;
  SimulateSummary summary;
  auto t0 = Clock::now();
  const std::vector<scene::LoadedObject> objects = scene::LoadObjects(config.scene);
  const physics_drop::Dropper physics(objects, config.scene.room, config.physics);
  const Timeline tl = BuildTimeline(config, objects, physics);
  summary.frames = tl.frames;
  summary.duration_s = tl.frames / tl.fps;
  summary.seconds_timeline = SecondsSince(t0);

  const fs::path out = options.out;
  const std::string renderer_used =
      options.renderer.empty() ? config.look.renderer : options.renderer;
  CheckAndWriteRunRecord(config, tl, cam, renderer_used, out);

  // Classes: the config's objects, then the hand.
  std::vector<std::string> names;
  for (const auto& o : objects) names.push_back(o.spec.name);
  const int hand_class = static_cast<int>(names.size());
  names.push_back("hand");

  recording::StreamIntrinsics si;
  si.camera = cam;
  si.depth_scale = config.sensor.depth_scale;
  recording::RecordingWriter writer(out, si);

  const DemoMeshes meshes(config.hand, objects);
  const HandColors colors = DrawHandColors(config.hand, config.seed);
  const auto looks = render::LoadObjectLooks(objects);
  const DemoScenes scenes =
      MakeDemoScenes(config, objects, render::LookPointers(looks), tl, colors);
  render::RasterSettings rs;
  rs.shadows = config.look.shadows;
  rs.ambient = static_cast<float>(config.look.ambient);
  rs.normals = false;
  rs.room_texture_size = 2048;
  // The rasterizer, or the path tracer for a few reference frames (minutes per frame at
  // 1280 x 720 here); both take the same scenes.
  const std::unique_ptr<render::Renderer> renderer =
      render::MakeRenderer(renderer_used, meshes.all, rs);
  FrameDrawer drawer(config, tl, cam, scenes, *renderer);

  const double scale2 = static_cast<double>(cam.width) * cam.width / (1280.0 * 1280.0);
  const FrameContext context{
      config,
      tl,
      cam,
      tl.world_from_camera.inverse(),
      tl.instance_object.size(),
      hand_class,
      std::max(1, static_cast<int>(std::lround(config.truth.min_label_pixels * scale2))),
      scenes.luminance,
      out};
  const int first = std::clamp(options.first_frame, 0, tl.frames);
  const int end = options.end_frame > 0 ? std::min(options.end_frame, tl.frames) : tl.frames;
  FrameStats totals;

  // Sensor, labels and files of the rendered frames run on two writer threads (frames take
  // turns) while the next frames render: up to two frames in flight, so that a writer is ready
  // whenever a frame is. Frames are independent, so the bytes do not change; a frame's files
  // are done when its colour is (resume looks at each frame).
  std::mutex totals_mutex;
  const auto process = [&](int f, const render::RenderResult& r, const Image<float>& color,
                           const std::vector<int>& amodal) {
    const FrameStats s = WriteFrame(context, writer, f, r, color, amodal);
    const std::lock_guard lock(totals_mutex);
    totals.seconds_sensor += s.seconds_sensor;
    totals.seconds_write += s.seconds_write;
    totals.hand_px += s.hand_px;
    totals.hand_valid += s.hand_valid;
    totals.obj_px += s.obj_px;
    totals.obj_valid += s.obj_valid;
    ++summary.written;
    if (options.progress && (summary.written % 30 == 0 || f + 1 == end)) {
      std::fprintf(stderr, "\rframe %d / %d", f + 1, tl.frames);
      std::fflush(stderr);
    }
  };

  std::array<BackgroundJob, 2> writers;  // after `process`: joined before it goes
  for (int f = first; f < end; ++f) {
    const fs::path label_file = out / "truth" / "labels" / (recording::FrameName(f) + ".txt");
    if (writer.HasFrame(f) && fs::exists(label_file)) {
      ++summary.skipped;
      continue;
    }
    t0 = Clock::now();
    render::RenderResult r = drawer.Draw(f);
    Image<float> color = std::move(r.color);  // the worker reads depth, ids and specular from r
    if (config.look.motion_blur) color = drawer.MotionBlurred(f);
    std::vector<int> amodal = drawer.AmodalPixels(f);
    summary.seconds_render += SecondsSince(t0);

    writers[static_cast<std::size_t>(f) % writers.size()].Start(
        [&process, f, r = std::move(r), color = std::move(color), amodal = std::move(amodal)] {
          process(f, r, color, amodal);
        });
  }
  for (BackgroundJob& w : writers) w.Wait();
  if (options.progress) std::fprintf(stderr, "\n");
  summary.seconds_sensor = totals.seconds_sensor;
  summary.seconds_write = totals.seconds_write;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  summary.hand_depth_valid =
      totals.hand_px > 0 ? static_cast<double>(totals.hand_valid) / totals.hand_px : nan;
  summary.object_depth_valid =
      totals.obj_px > 0 ? static_cast<double>(totals.obj_valid) / totals.obj_px : nan;

  std::vector<double> stamps;
  for (int f = 0; f < tl.frames; ++f) stamps.push_back(tl.Time(f));
  writer.Finish(stamps);
  WriteTruth(config, tl, cam, names, colors, out);
  log::Info("simulate-demo: {} frames ({:.1f} s) in {}: {} rendered, {} already there", tl.frames,
            summary.duration_s, out.string(), summary.written, summary.skipped);
  return summary;
}

}  // namespace cad2skill::demo
