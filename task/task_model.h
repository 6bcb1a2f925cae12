// The task model (docs/imitation.md): the ordered pick and place actions learned from one
// demonstration, each with its reach and move DMPs, grasp and release positions, pre/post poses
// P +/- delta along the approach axis, and the object's orientation at grasp and release; all
// in the robot's base frame (robot_from_camera from the config). Written as JSON; `plan` adapts
// it to a new start and new object positions.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/pose.h"
#include "dmp/dmp.h"

namespace cad2skill::task {

struct Action {
  std::string object;
  int grasp_frame = 0, release_frame = 0, reach_start_frame = 0;
  double grasp_time_s = 0, release_time_s = 0;
  Eigen::Vector3d grasp = Eigen::Vector3d::Zero();    // hand position at the grasp (robot frame)
  Eigen::Vector3d release = Eigen::Vector3d::Zero();  // hand position at the release
  Eigen::Vector3d object_initial = Eigen::Vector3d::Zero();  // the object before the pick
  Eigen::Vector3d object_final = Eigen::Vector3d::Zero();    // and after the place
  double grasp_angle_rad = 0, release_angle_rad = 0;  // the object's oriented box, image plane
  Eigen::Vector3d pre_grasp, post_grasp, pre_release, post_release;
  dmp::Dmp reach, move;
};

struct TaskModel {
  std::string recording;
  double fps = 30;
  Pose robot_from_camera = Pose::Identity();
  Eigen::Vector3d approach_axis{0, 0, 1};  // robot frame, unit; pre/post = P + delta * axis
  double approach_offset_m = 0.05;
  // Where the axis came from: "config", "robot_z" (robot_from_camera given) or "table_plane"
  // (the table's normal estimated from the recording's depth, toward the camera).
  std::string approach_source = "config";
  bool table_found = false;  // the table plane's estimate (trajectory/table_plane.h)
  Eigen::Vector3d table_normal_camera = Eigen::Vector3d::Zero();
  double table_distance_m = 0, table_inlier_fraction = 0;
  int table_frames = 0;
  std::vector<Action> actions;  // in order

  std::string ToJson() const;
  // Throws Error naming `source` and the key.
  static TaskModel FromJson(const std::string& text, const std::string& source);
};

struct Waypoint {
  double time_s = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // robot frame
  bool gripper_closed = false;
  std::string phase;  // reach, approach, grasp, lift, move, lower, release, retreat
  std::string object;
};

struct PlanOptions {
  double dt = 0.02;                  // waypoint spacing of the DMP rollouts
  double approach_speed_mps = 0.05;  // straight moves between pre/post poses and P
  double gripper_s = 0.5;            // pause while the gripper closes or opens
  // A DMP's position at tau is not its goal (the forcing term has not died out): each rollout
  // is integrated past tau, up to `max_extra_tau` times tau more, until it is within
  // `goal_tolerance_m` of its goal; what is left is closed by a straight step to the goal.
  double goal_tolerance_m = 5e-4;
  double max_extra_tau = 2.0;
  // Every waypoint must be finite, within `max_reach_m` of the robot frame's origin and inside
  // the box [workspace_min, workspace_max] (robot frame, metres); otherwise Plan throws, naming
  // the skill, the waypoint and the value.
  double max_reach_m = 2.0;
  Eigen::Vector3d workspace_min = Eigen::Vector3d::Constant(-1e9);
  Eigen::Vector3d workspace_max = Eigen::Vector3d::Constant(1e9);
};

// How far each DMP rollout of a plan ended from its goal, and how long it ran past tau.
struct SkillLanding {
  std::string object, skill;  // skill: reach or move
  double gap_at_tau_m = 0;    // distance to the goal at tau
  double gap_m = 0;           // at the end of the rollout (before the closing step)
  double extra_s = 0;         // integrated past tau
};

// Adapts the task: the reach DMP from the current position to the pre-grasp pose above the
// object's new position (`objects`: name -> new initial position, robot frame; objects not
// given keep theirs), approach, grasp, lift, the move DMP to the pre-release pose, lower,
// release, retreat; the next action starts there. Throws Error for an unknown object name, a
// degenerate approach axis, and a waypoint outside the workspace (PlanOptions).
std::vector<Waypoint> Plan(const TaskModel& task, const Eigen::Vector3d& start,
                           const std::map<std::string, Eigen::Vector3d>& objects,
                           const PlanOptions& options = {},
                           std::vector<SkillLanding>* landings = nullptr);

// time_s,x,y,z,gripper,phase,object
std::string WaypointsCsv(const std::vector<Waypoint>& waypoints);
// A URScript program for UR arms: movel through the waypoints (tool pointing down, blended),
// set_tool_digital_out for the gripper.
std::string UrScript(const std::vector<Waypoint>& waypoints,
                     const std::string& name = "cad2skill_task");

// The plan's two outputs in `dir` (created): waypoints.csv and program.script, each written to a
// temporary name and renamed. `plan` and the pipeline's plan stage both write through it.
void WritePlan(const std::filesystem::path& dir, const std::vector<Waypoint>& waypoints);

}  // namespace cad2skill::task
