#include "task/task_model.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill::task {
namespace {

nlohmann::json V(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector3d ReadV(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3)
    throw Error(fmt::format("{}: '{}' must be [x, y, z]", where, key));
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[key][static_cast<std::size_t>(i)].is_number())
      throw Error(fmt::format("{}: '{}' must hold numbers", where, key));
    v[i] = j[key][static_cast<std::size_t>(i)].get<double>();
  }
  return v;
}

double ReadD(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_number())
    throw Error(fmt::format("{}: missing or non-numeric '{}'", where, key));
  return j[key].get<double>();
}

// A frame index or count: a whole number from 0 to 10^9 (casting a larger number to int would
// be undefined, and a silently wrong frame).
int ReadFrame(const nlohmann::json& j, const char* key, const std::string& where) {
  const double v = ReadD(j, key, where);
  if (!(v >= 0 && v <= 1e9) || v != std::floor(v))
    throw Error(fmt::format("{}: '{}' is {}, not a frame number (a whole number from 0)", where,
                            key, j[key].dump()));
  return static_cast<int>(v);
}

}  // namespace

std::string TaskModel::ToJson() const {
  nlohmann::ordered_json j;
  j["format"] = "cad2skill-task-1";
  j["recording"] = recording;
  j["fps"] = fps;
  nlohmann::ordered_json m = nlohmann::ordered_json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int c = 0; c < 4; ++c) row.push_back(robot_from_camera.matrix()(r, c));
    m.push_back(row);
  }
  j["robot_from_camera"] = m;
  j["approach_axis"] = V(approach_axis);
  j["approach_offset_m"] = approach_offset_m;
  j["approach_source"] = approach_source;
  if (table_found)
    j["table"] = {{"normal_camera", V(table_normal_camera)},
                  {"normal_robot", V(robot_from_camera.linear() * table_normal_camera)},
                  {"distance_m", table_distance_m},
                  {"inlier_fraction", table_inlier_fraction},
                  {"frames", table_frames}};
  j["actions"] = nlohmann::ordered_json::array();
  for (const auto& a : actions) {
    nlohmann::ordered_json x;
    x["object"] = a.object;
    x["reach_start_frame"] = a.reach_start_frame;
    x["grasp_frame"] = a.grasp_frame;
    x["release_frame"] = a.release_frame;
    x["grasp_time_s"] = a.grasp_time_s;
    x["release_time_s"] = a.release_time_s;
    x["grasp"] = V(a.grasp);
    x["release"] = V(a.release);
    x["object_initial"] = V(a.object_initial);
    x["object_final"] = V(a.object_final);
    x["grasp_angle_rad"] = a.grasp_angle_rad;
    x["release_angle_rad"] = a.release_angle_rad;
    x["pre_grasp"] = V(a.pre_grasp);
    x["post_grasp"] = V(a.post_grasp);
    x["pre_release"] = V(a.pre_release);
    x["post_release"] = V(a.post_release);
    x["skills"] = {{"reach", nlohmann::ordered_json::parse(a.reach.ToJson())},
                   {"move", nlohmann::ordered_json::parse(a.move.ToJson())}};
    j["actions"].push_back(x);
  }
  return j.dump(2) + "\n";
}

TaskModel TaskModel::FromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", source, e.what()));
  }
  if (!j.is_object() || !j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "cad2skill-task-1")
    throw Error(
        fmt::format("{}: not a cad2skill task model (format must be cad2skill-task-1)", source));
  TaskModel t;
  if (j.contains("recording") && !j["recording"].is_string())
    throw Error(fmt::format("{}: 'recording' must be a string", source));
  t.recording = j.value("recording", "");
  t.fps = ReadD(j, "fps", source);
  if (!(t.fps > 0))
    throw Error(fmt::format("{}: 'fps' is {}, not a positive frame rate", source, t.fps));
  const auto& m = j["robot_from_camera"];
  if (!m.is_array() || m.size() != 4)
    throw Error(fmt::format("{}: 'robot_from_camera' must be 4 x 4", source));
  for (int r = 0; r < 4; ++r) {
    const auto& row = m[static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != 4)
      throw Error(fmt::format("{}: 'robot_from_camera' row {} must hold 4 numbers", source, r));
    for (int c = 0; c < 4; ++c) {
      const auto& v = row[static_cast<std::size_t>(c)];
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw Error(fmt::format("{}: 'robot_from_camera'[{}][{}] is {}, not a finite number",
                                source, r, c, v.dump()));
      t.robot_from_camera.matrix()(r, c) = v.get<double>();
    }
  }
  t.approach_axis = ReadV(j, "approach_axis", source);
  t.approach_offset_m = ReadD(j, "approach_offset_m", source);
  if (j.contains("approach_source")) {
    if (!j["approach_source"].is_string())
      throw Error(fmt::format("{}: 'approach_source' must be a string", source));
    t.approach_source = j["approach_source"].get<std::string>();
  }
  if (j.contains("table")) {
    const auto& tb = j["table"];
    const std::string where = source + ": table";
    if (!tb.is_object()) throw Error(where + " must be an object");
    t.table_found = true;
    t.table_normal_camera = ReadV(tb, "normal_camera", where);
    t.table_distance_m = ReadD(tb, "distance_m", where);
    t.table_inlier_fraction = ReadD(tb, "inlier_fraction", where);
    t.table_frames = ReadFrame(tb, "frames", where);
  }
  if (!j.contains("actions") || !j["actions"].is_array())
    throw Error(fmt::format("{}: 'actions' must be a list", source));
  for (std::size_t i = 0; i < j["actions"].size(); ++i) {
    const auto& x = j["actions"][i];
    const std::string where = fmt::format("{}: actions[{}]", source, i);
    Action a;
    if (!x.is_object() || !x.contains("object") || !x["object"].is_string())
      throw Error(where + ": missing 'object' (a name)");
    a.object = x.value("object", "");
    if (a.object.empty()) throw Error(where + ": missing 'object'");
    a.reach_start_frame = ReadFrame(x, "reach_start_frame", where);
    a.grasp_frame = ReadFrame(x, "grasp_frame", where);
    a.release_frame = ReadFrame(x, "release_frame", where);
    a.grasp_time_s = ReadD(x, "grasp_time_s", where);
    a.release_time_s = ReadD(x, "release_time_s", where);
    a.grasp = ReadV(x, "grasp", where);
    a.release = ReadV(x, "release", where);
    a.object_initial = ReadV(x, "object_initial", where);
    a.object_final = ReadV(x, "object_final", where);
    a.grasp_angle_rad = ReadD(x, "grasp_angle_rad", where);
    a.release_angle_rad = ReadD(x, "release_angle_rad", where);
    a.pre_grasp = ReadV(x, "pre_grasp", where);
    a.post_grasp = ReadV(x, "post_grasp", where);
    a.pre_release = ReadV(x, "pre_release", where);
    a.post_release = ReadV(x, "post_release", where);
    if (!x.contains("skills") || !x["skills"].contains("reach") || !x["skills"].contains("move"))
      throw Error(where + ": 'skills' needs 'reach' and 'move'");
    a.reach = dmp::Dmp::FromJson(x["skills"]["reach"].dump(), where + ".skills.reach");
    a.move = dmp::Dmp::FromJson(x["skills"]["move"].dump(), where + ".skills.move");
    t.actions.push_back(std::move(a));
  }
  return t;
}

std::vector<Waypoint> Plan(const TaskModel& task, const Eigen::Vector3d& start,
                           const std::map<std::string, Eigen::Vector3d>& objects,
                           const PlanOptions& o, std::vector<SkillLanding>* landings) {
  for (const auto& [name, p] : objects) {
    bool known = false;
    for (const auto& a : task.actions) known = known || a.object == name;
    if (!known) throw Error(fmt::format("plan: the task has no object '{}'", name));
  }
  const auto vec = [](const Eigen::Vector3d& v) {
    return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z());
  };
  if (!task.approach_axis.allFinite() || !(task.approach_axis.norm() > 1e-9))
    throw Error(
        fmt::format("plan: the task's approach_axis {} has no direction", vec(task.approach_axis)));
  if (!std::isfinite(task.approach_offset_m) || task.approach_offset_m < 0)
    throw Error(fmt::format("plan: the task's approach_offset_m {} must be finite and >= 0",
                            task.approach_offset_m));
  if (!start.allFinite()) throw Error(fmt::format("plan: the start {} is not finite", vec(start)));
  for (const auto& [name, p] : objects)
    if (!p.allFinite())
      throw Error(fmt::format("plan: object '{}' at {} is not finite", name, vec(p)));
  std::vector<Waypoint> out;
  double t = 0;
  Eigen::Vector3d at = start;
  out.push_back({t, at, false, "start", ""});
  const Eigen::Vector3d up = task.approach_axis.normalized() * task.approach_offset_m;
  const auto straight = [&](const Eigen::Vector3d& to, bool closed, const std::string& phase,
                            const std::string& object) {
    const double dur = std::max(o.dt, (to - at).norm() / o.approach_speed_mps);
    const int steps = std::max(1, static_cast<int>(std::ceil(dur / o.dt)));
    for (int k = 1; k <= steps; ++k) {
      const double s = static_cast<double>(k) / steps;
      out.push_back({t + s * dur, at + s * (to - at), closed, phase, object});
    }
    t += dur;
    at = to;
  };
  const auto rollout = [&](const dmp::Dmp& d, const Eigen::Vector3d& to, bool closed,
                           const std::string& phase, const std::string& object) {
    // Past tau until within the tolerance of the goal (docs/imitation.md, "Plan").
    // Row k of a rollout is at time k dt (Dmp::TimeGrid).
    const Eigen::MatrixXd r = d.Rollout(at, to, o.dt, -1, d.tau() * (1 + o.max_extra_tau));
    const auto step_time = [&](long k) { return static_cast<double>(k) * o.dt; };
    long end = 0;
    while (end + 1 < r.rows() && step_time(end) < d.tau() - 1e-12) ++end;
    SkillLanding landing{object, phase, (r.row(end).transpose() - to).norm(), 0, 0};
    while (end + 1 < r.rows() && (r.row(end).transpose() - to).norm() > o.goal_tolerance_m) ++end;
    landing.gap_m = (r.row(end).transpose() - to).norm();
    landing.extra_s = std::max(0.0, step_time(end) - d.tau());
    for (long k = 1; k <= end; ++k)
      out.push_back({t + step_time(k), r.row(k).transpose(), closed, phase, object});
    t += step_time(end);
    at = r.row(end).transpose();
    if (landing.gap_m > 1e-12) {  // the closing step: land on the goal
      t += o.dt;
      out.push_back({t, to, closed, phase, object});
      at = to;
    }
    if (landings) landings->push_back(landing);
  };
  const auto hold = [&](bool closed, const std::string& phase, const std::string& object) {
    t += o.gripper_s;
    out.push_back({t, at, closed, phase, object});
  };
  for (const auto& a : task.actions) {
    // The grasp point keeps its offset from the object; the object may have moved.
    const auto it = objects.find(a.object);
    const Eigen::Vector3d shift = it == objects.end()
                                      ? Eigen::Vector3d::Zero()
                                      : Eigen::Vector3d(it->second - a.object_initial);
    const Eigen::Vector3d grasp = a.grasp + shift;
    rollout(a.reach, grasp + up, false, "reach", a.object);
    straight(grasp, false, "approach", a.object);
    hold(true, "grasp", a.object);
    straight(grasp + up, true, "lift", a.object);
    rollout(a.move, a.release + up, true, "move", a.object);
    straight(a.release, true, "lower", a.object);
    hold(false, "release", a.object);
    straight(a.release + up, false, "retreat", a.object);
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Waypoint& w = out[i];
    const Eigen::Vector3d& p = w.position;
    const bool inside = p.allFinite() && p.norm() <= o.max_reach_m &&
                        (p.array() >= o.workspace_min.array()).all() &&
                        (p.array() <= o.workspace_max.array()).all();
    if (!inside)
      throw Error(fmt::format(
          "plan: waypoint {} ({} {}) at {} m is outside the workspace (reach {} m, box {} .. {}): "
          "check the task's robot_from_camera transform, its skills and the object positions",
          i, w.phase, w.object, vec(p), o.max_reach_m, vec(o.workspace_min), vec(o.workspace_max)));
  }
  return out;
}

std::string WaypointsCsv(const std::vector<Waypoint>& w) {
  std::string s = "time_s,x,y,z,gripper,phase,object\n";
  for (const auto& p : w)
    s += fmt::format("{:.3f},{:.6f},{:.6f},{:.6f},{},{},{}\n", p.time_s, p.position.x(),
                     p.position.y(), p.position.z(), p.gripper_closed ? "closed" : "open", p.phase,
                     p.object);
  return s;
}

namespace {

// What may enter a URScript string literal: letters, digits and " _-.:/"; anything else
// (quotes, backslashes, newlines, non-ASCII) becomes '_', so a name cannot end the literal.
std::string ScriptText(const std::string& text) {
  std::string out;
  for (const unsigned char c : text) {
    const bool ok =
        std::isalnum(c) || c == ' ' || c == '_' || c == '-' || c == '.' || c == ':' || c == '/';
    out += ok && c < 128 ? static_cast<char>(c) : '_';
  }
  return out;
}

// A URScript identifier: letters, digits and '_', not starting with a digit.
std::string ScriptIdentifier(const std::string& name) {
  std::string out;
  for (const unsigned char c : name) out += std::isalnum(c) && c < 128 ? static_cast<char>(c) : '_';
  if (out.empty() || std::isdigit(static_cast<unsigned char>(out[0]))) out = "task_" + out;
  return out;
}

}  // namespace

std::string UrScript(const std::vector<Waypoint>& w, const std::string& name) {
  // The program's steps first (messages, gripper, moves), then the blend radii: 2 mm, but never
  // more than half the distance to the neighbouring move (URScript skips or faults on overlapping
  // blends).
  struct Step {
    explicit Step(std::string line) : text(std::move(line)) {}
    explicit Step(const Eigen::Vector3d& at) : move(true), p(at) {}
    std::string text;  // a line other than a move
    bool move = false;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
  };
  std::vector<Step> steps;
  bool closed = false;
  std::string phase;
  for (std::size_t i = 0; i < w.size(); ++i) {
    const Waypoint& p = w[i];
    if (p.phase != phase) {
      steps.emplace_back(
          fmt::format("  textmsg(\"{} {}\")\n", ScriptText(p.phase), ScriptText(p.object)));
      phase = p.phase;
    }
    if (p.gripper_closed != closed) {
      steps.emplace_back(fmt::format("  set_tool_digital_out(0, {})\n  sleep(0.5)\n",
                                     p.gripper_closed ? "True" : "False"));
      closed = p.gripper_closed;
    }
    // Every fifth DMP sample (and every straight-move sample).
    if (i % 5 != 0 && i + 1 != w.size() && (p.phase == "reach" || p.phase == "move")) continue;
    steps.emplace_back(p.position);
  }
  std::vector<std::size_t> moves;
  for (std::size_t k = 0; k < steps.size(); ++k)
    if (steps[k].move) moves.push_back(k);
  std::string s = fmt::format(
      "# Generated by cad2skill: {} waypoints. Tool pointing down (rotation vector [0, pi, 0]),\n"
      "# gripper on tool digital output 0 (True = closed). Check the workspace before running.\n"
      "def {}():\n  set_tcp(p[0, 0, 0, 0, 0, 0])\n  set_tool_digital_out(0, False)\n",
      w.size(), ScriptIdentifier(name));
  std::size_t m = 0;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    if (!steps[k].move) {
      s += steps[k].text;
      continue;
    }
    double r = 0.002;
    const Eigen::Vector3d& p = steps[k].p;
    if (m > 0) r = std::min(r, 0.5 * (p - steps[moves[m - 1]].p).norm());
    if (m + 1 < moves.size()) {
      r = std::min(r, 0.5 * (steps[moves[m + 1]].p - p).norm());
    } else {
      r = 0;  // the last move stops there
    }
    // A stop for the gripper: no blend into a move that follows a gripper command.
    if (k + 1 < steps.size() && !steps[k + 1].move) r = 0;
    s += fmt::format("  movel(p[{:.5f}, {:.5f}, {:.5f}, 0, 3.14159, 0], a=0.5, v=0.25, r={:.5f})\n",
                     p.x(), p.y(), p.z(), r);
    ++m;
  }
  s += fmt::format("end\n{}()\n", ScriptIdentifier(name));
  return s;
}

void WritePlan(const std::filesystem::path& dir, const std::vector<Waypoint>& waypoints) {
  std::filesystem::create_directories(dir);
  WriteFileAtomic(dir / "waypoints.csv", WaypointsCsv(waypoints));
  WriteFileAtomic(dir / "program.script", UrScript(waypoints));
}

}  // namespace cad2skill::task
