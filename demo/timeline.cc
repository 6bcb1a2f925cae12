#include "demo/timeline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "assets/primitives.h"
#include "core/color.h"
#include "core/error.h"
#include "core/log.h"
#include "core/rng.h"
#include "render/randomize.h"

namespace cad2skill::demo {
namespace {

double Rad(double deg) { return deg * std::numbers::pi / 180.0; }

Pose Translate(const Eigen::Vector3d& t) {
  Pose p = Pose::Identity();
  p.translation() = t;
  return p;
}

Pose YawPose(const Eigen::Vector3d& t, double yaw) {
  Pose p = Translate(t);
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return p;
}

double MinimumJerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
}

// One stretch of the hand's motion: minimum jerk from (p0, yaw0) to (p1, yaw1).
struct Segment {
  double t0 = 0, t1 = 0;
  Eigen::Vector3d p0, p1;
  double yaw0 = 0, yaw1 = 0;
};

// Extent of a piece's vertices in the xy plane after a yaw about its origin.
struct Footprint {
  Eigen::Vector2d min, max;
};
Footprint FootprintAt(const Mesh& mesh, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Footprint f{Eigen::Vector2d::Constant(1e9), Eigen::Vector2d::Constant(-1e9)};
  for (const auto& p : mesh.positions) {
    const Eigen::Vector2d q(c * p.x() - s * p.y(), s * p.x() + c * p.y());
    f.min = f.min.cwiseMin(q);
    f.max = f.max.cwiseMax(q);
  }
  return f;
}

struct Slot {
  Eigen::Vector2d centre;  // box frame
  double rel_yaw = 0;      // piece yaw relative to the box
};

// A grid of slots for the pieces in a box; each piece's footprint must fit its cell with the
// clearance. Throws Error naming the box, its inside and the piece that does not fit.
std::vector<Slot> LayOut(const std::string& box_name, const BoxInterior& in,
                         const std::vector<const Mesh*>& pieces,
                         const std::vector<std::string>& names, const TaskConfig& task, Rng& rng) {
  const int n = static_cast<int>(pieces.size());
  const Eigen::Vector2d size = in.inner_max - in.inner_min;
  // The longer side of the box takes the larger grid dimension.
  int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  int rows = (n + cols - 1) / cols;
  if (size.y() > size.x()) std::swap(cols, rows);
  const Eigen::Vector2d cell(size.x() / cols, size.y() / rows);
  std::vector<Slot> slots;
  for (int i = 0; i < n; ++i) {
    const int cx = i % cols, cy = i / cols;
    const Eigen::Vector2d centre =
        in.inner_min + Eigen::Vector2d((cx + 0.5) * cell.x(), (cy + 0.5) * cell.y());
    const double drawn = Rad(task.piece_yaw_deg.Sample(rng));
    const double jx = rng.Uniform(-1, 1), jy = rng.Uniform(-1, 1);
    bool placed = false;
    for (double yaw : {drawn, 0.0, std::numbers::pi / 2}) {
      const Footprint f = FootprintAt(*pieces[static_cast<std::size_t>(i)], yaw);
      const Eigen::Vector2d half = 0.5 * cell - Eigen::Vector2d::Constant(task.clearance_m);
      const Eigen::Vector2d slack_lo = -half - f.min, slack_hi = half - f.max;  // offsets allowed
      if (slack_lo.x() > slack_hi.x() || slack_lo.y() > slack_hi.y()) continue;
      const Eigen::Vector2d mid = 0.5 * (slack_lo + slack_hi), span = 0.5 * (slack_hi - slack_lo);
      slots.push_back({centre + mid + 0.5 * Eigen::Vector2d(jx * span.x(), jy * span.y()), yaw});
      placed = true;
      break;
    }
    if (!placed) {
      const Footprint f = FootprintAt(*pieces[static_cast<std::size_t>(i)], 0.0);
      throw Error(fmt::format(
          "box '{}' (inside {:.3f} x {:.3f} m) cannot hold the {} pieces: in a {} x {} grid a "
          "slot is {:.3f} x {:.3f} m, and '{}' needs {:.3f} x {:.3f} m plus {:.3f} m clearance "
          "on each side",
          box_name, size.x(), size.y(), n, cols, rows, cell.x(), cell.y(),
          names[static_cast<std::size_t>(i)], f.max.x() - f.min.x(), f.max.y() - f.min.y(),
          task.clearance_m));
    }
  }
  return slots;
}

Eigen::Vector3d CameraOffset(const std::string& preset) {
  // Looking down at 55-80 degrees from the demonstrator's opposite side (+y), as a tripod
  // camera over a table would; the walls of the boxes hide less from higher up.
  if (preset == "front") return {0.0, 0.42, 0.66};
  if (preset == "high") return {0.0, 0.14, 0.80};
  if (preset == "left") return {-0.36, 0.36, 0.62};
  if (preset == "right") return {0.36, 0.36, 0.62};
  if (preset == "side") return {-0.56, -0.08, 0.62};
  throw Error("unknown camera preset '" + preset + "'");
}

bool InView(const CameraIntrinsics& cam, const Pose& camera_from_world, const Eigen::Vector3d& p,
            double margin_px) {
  const auto px = cam.Project(camera_from_world * p);
  return px && px->x() >= -margin_px && px->y() >= -margin_px &&
         px->x() <= cam.width - 1 + margin_px && px->y() <= cam.height - 1 + margin_px;
}

}  // namespace

Mesh MakeHandMesh() {
  const auto add_box = [](Mesh& m, const Eigen::Vector3d& size, const Eigen::Vector3d& centre) {
    Mesh b = assets::MakeBox(size);
    for (auto& p : b.positions) p += centre.cast<float>();
    AppendMesh(m, b);
  };
  Mesh hand;
  const double palm_x = 0.080, palm_y = 0.085, palm_z = 0.022;
  add_box(hand, {palm_x, palm_y, palm_z}, Eigen::Vector3d::Zero());
  // A pinch grasp: two pairs of fingers reach forward from the palm's front edge on either
  // side of the piece and bend down beyond its far side; the thumb comes down on its near side.
  // From above the piece shows between the fingers, as a pinched block does.
  for (const double y : {-0.036, -0.022, 0.022, 0.036}) {
    add_box(hand, {0.060, 0.012, 0.012}, {0.070, y, -0.004});
    add_box(hand, {0.012, 0.012, 0.022}, {0.100, y, -0.018});
  }
  add_box(hand, {0.012, 0.022, 0.028}, {0.046, 0.0, -0.020});
  // Knuckle ridge and wrist stub give the silhouette a hand's proportions.
  add_box(hand, {0.02, palm_y * 0.95, 0.012}, {0.03, 0.0, palm_z / 2 + 0.004});
  add_box(hand, {0.05, 0.06, 0.03}, {-0.06, 0.0, 0.004});
  return hand;
}

HandColors DrawHandColors(const HandConfig& hand, std::uint64_t seed) {
  HandColors c{Eigen::Vector3d(hand.color[0], hand.color[1], hand.color[2]),
               Eigen::Vector3d(hand.sleeve_color[0], hand.sleeve_color[1], hand.sleeve_color[2])};
  if (!hand.random_colors) return c;
  Rng rng(DeriveSeed(seed, RngStream::kDemo, {4}));
  const Eigen::Vector3d light(kSkinLight[0], kSkinLight[1], kSkinLight[2]),
      dark(kSkinDark[0], kSkinDark[1], kSkinDark[2]);
  c.skin = light + rng.Uniform() * (dark - light);
  // The sleeve: HSV with any hue, some saturation, dark to mid value (linear).
  const double hue = rng.Uniform(0, 6),
               sat = rng.Uniform(kSleeveSaturation[0], kSleeveSaturation[1]),
               val = rng.Uniform(kSleeveValue[0], kSleeveValue[1]);
  c.sleeve = HsvToRgb(hue, sat, val);
  return c;
}

Mesh MakeForearmMesh(double length_m, double width_m, double pitch_rad) {
  Mesh arm = assets::MakeBox({length_m, width_m, 0.8 * width_m});
  const Eigen::Vector3d dir(-std::cos(pitch_rad), 0, std::sin(pitch_rad));
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();  // x along dir
  const Eigen::Vector3d wrist(-0.06, 0, 0.004);
  for (auto& p : arm.positions)
    p = (rot * p.cast<double>() + wrist + 0.5 * length_m * dir).cast<float>();
  for (auto& n : arm.normals) n = (rot * n.cast<double>()).cast<float>();
  return arm;
}

double RayMesh(const Mesh& mesh, const Pose& world_from_mesh, const Eigen::Vector3d& origin,
               const Eigen::Vector3d& direction) {
  const Pose mesh_from_world = world_from_mesh.inverse();
  const Eigen::Vector3d o = mesh_from_world * origin;
  const Eigen::Vector3d d = mesh_from_world.linear() * direction;
  return RayMeshDistance(mesh, o, d, 1e-9, 1e-14);
}

BoxInterior FindBoxInterior(const Mesh& box, const std::string& name) {
  const AxisBox b = Bounds(box);
  BoxInterior in;
  in.centre = 0.5 * (b.min + b.max).head<2>();
  in.rim_z = b.max.z();
  const Eigen::Vector3d top(in.centre.x(), in.centre.y(), b.max.z() + 0.01);
  const double down = RayMesh(box, Pose::Identity(), top, -Eigen::Vector3d::UnitZ());
  if (!std::isfinite(down) || top.z() - down >= b.max.z() - 1e-4)
    throw Error(
        fmt::format("box '{}': a ray down its middle hits no floor below the rim (is it "
                    "an open box with its opening up, +z?)",
                    name));
  in.floor_z = top.z() - down;
  const Eigen::Vector3d mid(in.centre.x(), in.centre.y(), 0.5 * (in.floor_z + in.rim_z));
  const auto wall = [&](const Eigen::Vector3d& dir) {
    const double t = RayMesh(box, Pose::Identity(), mid, dir);
    if (!std::isfinite(t)) throw Error(fmt::format("box '{}': no wall around its middle", name));
    return t;
  };
  in.inner_min =
      in.centre - Eigen::Vector2d(wall(-Eigen::Vector3d::UnitX()), wall(-Eigen::Vector3d::UnitY()));
  in.inner_max =
      in.centre + Eigen::Vector2d(wall(Eigen::Vector3d::UnitX()), wall(Eigen::Vector3d::UnitY()));
  return in;
}

Timeline BuildTimeline(const DemoConfig& config, const std::vector<scene::LoadedObject>& objects,
                       const physics_drop::Dropper& physics) {
  const TaskConfig& task = config.task;
  const HandConfig& hc = config.hand;
  const auto find = [&](const std::string& name) {
    for (std::size_t i = 0; i < objects.size(); ++i)
      if (objects[i].spec.name == name) return static_cast<int>(i);
    throw Error("simulate-demo: no object named '" + name + "'");
  };
  const int src = find(task.source_box), tgt = find(task.target_box);
  std::vector<int> piece_objects;
  std::vector<const Mesh*> piece_meshes;
  for (const auto& p : task.pieces) {
    piece_objects.push_back(find(p));
    piece_meshes.push_back(&objects[static_cast<std::size_t>(piece_objects.back())].mesh);
  }
  const std::size_t n = piece_objects.size();
  if (n == 0) throw Error("simulate-demo: task.pieces is empty");

  Rng layout_rng(DeriveSeed(config.seed, RngStream::kDemo, {0}));
  Rng motion_rng(DeriveSeed(config.seed, RngStream::kDemo, {1}));

  // Boxes on the table: their bounds' centre at the configured position, bottom at z = 0.
  const auto place_box = [&](int object, const Eigen::Vector2d& xy, double yaw_deg,
                             BoxInterior* interior) {
    const Mesh& m = objects[static_cast<std::size_t>(object)].mesh;
    *interior = FindBoxInterior(m, objects[static_cast<std::size_t>(object)].spec.name);
    const AxisBox b = Bounds(m);
    return YawPose({xy.x(), xy.y(), -b.min.z()}, Rad(yaw_deg)) *
           Translate({-interior->centre.x(), -interior->centre.y(), 0});
  };
  BoxInterior src_in, tgt_in;
  const Pose world_from_src = place_box(src, task.source_position, task.source_yaw_deg, &src_in);
  const Pose world_from_tgt = place_box(tgt, task.target_position, task.target_yaw_deg, &tgt_in);
  const std::vector<Slot> src_slots =
      LayOut(task.source_box, src_in, piece_meshes, task.pieces, task, layout_rng);
  const std::vector<Slot> tgt_slots =
      LayOut(task.target_box, tgt_in, piece_meshes, task.pieces, task, layout_rng);

  Timeline tl;
  tl.fps = task.fps;
  tl.instance_object = {src, tgt};
  for (int o : piece_objects) tl.instance_object.push_back(o);
  const std::size_t instances = tl.instance_object.size();

  // Camera: a preset around the boxes' midpoint, or custom; it must see both boxes whole.
  const Eigen::Vector3d centre(0.5 * (task.source_position + task.target_position).x(),
                               0.5 * (task.source_position + task.target_position).y(), 0.04);
  const CameraSetup& cs = config.camera;
  tl.camera_preset = cs.preset;
  tl.world_from_camera =
      cs.preset == "custom"
          ? render::LookAt(cs.position, cs.look_at, Rad(cs.inplane_deg))
          : render::LookAt(centre + CameraOffset(cs.preset), centre, Rad(cs.inplane_deg));
  const Pose camera_from_world = tl.world_from_camera.inverse();
  const CameraIntrinsics& cam = cs.intrinsics;
  for (const auto& [object, pose] :
       {std::pair{src, world_from_src}, std::pair{tgt, world_from_tgt}}) {
    const AxisBox b = Bounds(objects[static_cast<std::size_t>(object)].mesh);
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner((k & 1) ? b.max.x() : b.min.x(), (k & 2) ? b.max.y() : b.min.y(),
                                   (k & 4) ? b.max.z() : b.min.z());
      const Eigen::Vector3d w = pose * corner;
      if (InView(cam, camera_from_world, w, 0)) continue;
      const auto px = cam.Project(camera_from_world * w);
      throw Error(fmt::format(
          "camera '{}' does not see box '{}': its corner at ({:.3f}, {:.3f}, {:.3f}) m {} "
          "the {}x{} image; move the camera (camera.preset, or position/look_at) or the boxes",
          cs.preset, objects[static_cast<std::size_t>(object)].spec.name, w.x(), w.y(), w.z(),
          px ? fmt::format("projects to ({:.0f}, {:.0f}), outside", px->x(), px->y())
             : std::string("is behind the camera for"),
          cam.width, cam.height));
    }
  }

  // Pieces dropped 2 mm into their slots and settled with the boxes fixed.
  std::vector<scene::PlacedInstance> bodies(instances);
  bodies[0] = {src, world_from_src};
  bodies[1] = {tgt, world_from_tgt};
  std::vector<double> bottom(n), top(n);
  for (std::size_t i = 0; i < n; ++i) {
    const AxisBox b = Bounds(*piece_meshes[i]);
    bottom[i] = b.min.z();
    top[i] = b.max.z();
    const Eigen::Vector3d at =
        world_from_src * Eigen::Vector3d(src_slots[i].centre.x(), src_slots[i].centre.y(),
                                         src_in.floor_z - bottom[i] + 0.002);
    bodies[2 + i] = {piece_objects[i],
                     YawPose(at, Rad(task.source_yaw_deg) + src_slots[i].rel_yaw)};
  }
  std::vector<bool> fixed(instances, false);
  fixed[0] = fixed[1] = true;
  const auto settled =
      physics.Simulate(bodies, fixed, static_cast<int>(std::lround(1.5 * tl.fps)), 1.0 / tl.fps);
  std::vector<Pose> rest = settled.back();
  const double src_floor = (world_from_src * Eigen::Vector3d(0, 0, src_in.floor_z)).z();
  const double tgt_floor = (world_from_tgt * Eigen::Vector3d(0, 0, tgt_in.floor_z)).z();
  const double rim = std::max((world_from_src * Eigen::Vector3d(0, 0, src_in.rim_z)).z(),
                              (world_from_tgt * Eigen::Vector3d(0, 0, tgt_in.rim_z)).z());

  // The hand's path: segments back to back from lead_in; events at their times.
  // Where the piece's top centre sits in the hand frame while held: under the fingertips,
  // ahead of the palm and 15 mm below its centre.
  const Eigen::Vector3d grip(0.072, 0.0, -0.015);
  const double palm_offset = -grip.z();  // palm centre above the piece's top
  const auto palm_for = [&](const Eigen::Vector3d& piece_top, double hand_yaw) {
    return Eigen::Vector3d(piece_top -
                           Eigen::AngleAxisd(hand_yaw, Eigen::Vector3d::UnitZ()) * grip);
  };
  std::vector<Segment> segs;
  double t = task.lead_in_s;
  Eigen::Vector3d p = hc.home;
  double yaw = Rad(hc.yaw_deg);
  const auto move = [&](const Eigen::Vector3d& to, double to_yaw, double speed) {
    const double dist = (to - p).norm();
    const double dur = std::max(0.25, dist / speed + 0.1 * std::abs(to_yaw - yaw));
    segs.push_back({t, t + dur, p, to, yaw, to_yaw});
    t += dur;
    p = to;
    yaw = to_yaw;
    return dur;
  };
  const auto hold = [&](double dur) {
    segs.push_back({t, t + dur, p, p, yaw, yaw});
    t += dur;
  };
  struct Plan {
    double t_grasp = 0, t_release = 0;
    Pose world_from_hand_at_grasp;
    Pose world_from_hand_at_release;
    double delta_yaw = 0;
    Eigen::Vector3d place;  // piece origin when released
  };
  std::vector<Plan> plans(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = hc.speed_mps.Sample(motion_rng);
    const double vz = v * hc.vertical_speed_factor;
    const double hand_yaw = Rad(hc.yaw_deg + hc.yaw_jitter_deg.Sample(motion_rng));
    const Pose& r = rest[2 + i];
    const double piece_h = top[i] - bottom[i];
    const double carry_z = rim + hc.lift_m + piece_h + palm_offset;
    const Eigen::Vector3d grasp = palm_for(
        {r.translation().x(), r.translation().y(), r.translation().z() + top[i]}, hand_yaw);
    const double above_z = std::max(grasp.z() + hc.hover_m, carry_z);
    const double t0 = t;
    move({grasp.x(), grasp.y(), above_z}, hand_yaw, v);
    move(grasp, hand_yaw, vz);
    hold(hc.grasp_s.Sample(motion_rng));
    tl.reach_s += t - t0;
    Plan& plan = plans[i];
    plan.t_grasp = t;
    plan.world_from_hand_at_grasp = YawPose(grasp, hand_yaw);
    // Placed yaw and origin: the slot, the piece's height above the floor kept, 1 mm above it.
    const double rest_yaw =
        std::atan2(r.linear()(1, 0), r.linear()(0, 0));  // pieces rest flat: a yaw
    const double placed_yaw = Rad(task.target_yaw_deg) + tgt_slots[i].rel_yaw;
    double dyaw = std::remainder(placed_yaw - rest_yaw, 2 * std::numbers::pi);
    plan.delta_yaw = dyaw;
    const Eigen::Vector3d slot =
        world_from_tgt * Eigen::Vector3d(tgt_slots[i].centre.x(), tgt_slots[i].centre.y(), 0);
    plan.place = {slot.x(), slot.y(), tgt_floor + (r.translation().z() - src_floor) + 0.001};
    const Eigen::Vector3d place_palm =
        palm_for({slot.x(), slot.y(), plan.place.z() + top[i]}, hand_yaw + dyaw);
    const double t1 = t;
    move({grasp.x(), grasp.y(), carry_z}, hand_yaw, vz);
    move({place_palm.x(), place_palm.y(), carry_z}, hand_yaw + dyaw, v);
    move(place_palm, hand_yaw + dyaw, vz);
    tl.carry_s += t - t1;
    plan.t_release = t;
    plan.world_from_hand_at_release = YawPose(place_palm, hand_yaw + dyaw);
    hold(hc.release_s.Sample(motion_rng));
    move({place_palm.x(), place_palm.y(), carry_z}, hand_yaw + dyaw, vz);
    hold(hc.pause_s.Sample(motion_rng));
  }
  // Home, pushed out along its direction from the boxes until the hand is out of view.
  Eigen::Vector3d home = hc.home;
  const auto hand_visible = [&](const Eigen::Vector3d& at) {
    return InView(cam, camera_from_world, at, 0.15 * cam.width);
  };
  for (int k = 0; k < 40 && hand_visible(home); ++k) home = centre + 1.1 * (home - centre);
  if (hand_visible(home))
    log::Warn("simulate-demo: the hand's home ({:.2f}, {:.2f}, {:.2f}) is in view of camera '{}'",
              home.x(), home.y(), home.z(), cs.preset);
  tl.hand_home = home;
  if (!segs.empty()) segs.front().p0 = home;
  move(home, yaw, hc.speed_mps.Sample(motion_rng));
  const double hand_end = t;

  // Frames.
  const auto frame_of = [&](double time) {
    return static_cast<int>(std::ceil(time * tl.fps - 1e-9));
  };
  const int settle_frames = std::max(2, static_cast<int>(std::lround(task.settle_s * tl.fps)));
  tl.frames = std::max(frame_of(hand_end + task.lead_out_s) + 1,
                       frame_of(plans.back().t_release) + settle_frames + 1);
  tl.world_from_hand.resize(static_cast<std::size_t>(tl.frames), YawPose(home, yaw));
  tl.hand_present.assign(static_cast<std::size_t>(tl.frames), false);
  std::size_t s = 0;
  for (int f = 0; f < tl.frames; ++f) {
    const double tf = tl.Time(f);
    if (tf < task.lead_in_s || tf > hand_end) continue;
    while (s + 1 < segs.size() && tf > segs[s].t1) ++s;
    const Segment& g = segs[s];
    const double a = g.t1 > g.t0 ? MinimumJerk((tf - g.t0) / (g.t1 - g.t0)) : 1.0;
    tl.world_from_hand[static_cast<std::size_t>(f)] =
        YawPose(g.p0 + a * (g.p1 - g.p0), g.yaw0 + a * (g.yaw1 - g.yaw0));
    tl.hand_present[static_cast<std::size_t>(f)] = true;
  }

  tl.world_from_instance.assign(static_cast<std::size_t>(tl.frames), rest);
  std::vector<Pose> final_pose = rest;
  for (std::size_t i = 0; i < n; ++i) {
    const Plan& plan = plans[i];
    PieceEvents ev;
    ev.name = task.pieces[i];
    ev.object = piece_objects[i];
    ev.instance = static_cast<int>(2 + i);
    ev.grasp_frame = frame_of(plan.t_grasp);
    ev.release_frame = frame_of(plan.t_release);
    if (ev.grasp_frame >= ev.release_frame)
      throw Error(fmt::format("simulate-demo: '{}' is carried for less than a frame", ev.name));
    const Pose hand_from_piece = plan.world_from_hand_at_grasp.inverse() * rest[2 + i];
    ev.grasp_position = rest[2 + i].translation();
    // The piece where the hand lets go, then Bullet with everything else fixed.
    const Pose released = plan.world_from_hand_at_release * hand_from_piece;
    ev.release_position = released.translation();
    std::vector<scene::PlacedInstance> world(instances);
    std::vector<bool> still(instances, true);
    for (std::size_t k = 0; k < instances; ++k) world[k] = {tl.instance_object[k], final_pose[k]};
    world[2 + i].world_from_object = released;
    still[2 + i] = false;
    const auto sim = physics.Simulate(world, still, settle_frames, 1.0 / tl.fps);
    int last_moving = -1;
    Pose prev = released;
    for (int k = 0; k < settle_frames; ++k) {
      const Pose& now = sim[static_cast<std::size_t>(k)][2 + i];
      const double moved = (now.translation() - prev.translation()).norm();
      const double turned = Eigen::AngleAxisd(now.linear() * prev.linear().transpose()).angle();
      if (moved > 1e-4 || turned > 2e-3) last_moving = k;
      prev = now;
    }
    const Pose final_i = sim.back()[2 + i];
    final_pose[2 + i] = final_i;
    ev.settled_frame = ev.release_frame + last_moving + 1;
    for (int f = 0; f < tl.frames; ++f) {
      Pose& out = tl.world_from_instance[static_cast<std::size_t>(f)][2 + i];
      if (f < ev.grasp_frame) continue;
      if (f < ev.release_frame)
        out = tl.world_from_hand[static_cast<std::size_t>(f)] * hand_from_piece;
      else if (f < ev.settled_frame)
        out = sim[static_cast<std::size_t>(f - ev.release_frame)][2 + i];
      else
        out = final_i;
    }
    tl.pieces.push_back(ev);
  }
  return tl;
}

}  // namespace cad2skill::demo
