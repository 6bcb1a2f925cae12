// The table from the recording's depth. Without a robot_from_camera transform the task model's
// robot frame is the camera's, and the camera's z (its viewing direction) points into the table:
// pre-grasp poses along it would lie below the grasp. The direction away from the table is its
// normal, pointing to the camera: a robust plane fit (RANSAC, then least squares on the inliers)
// on the hand-free frames' median depth. The table is taken to be the largest plane in view.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/image.h"

namespace cad2skill::trajectory {

struct PlaneFitOptions {
  int max_points = 20000;             // sampled on a regular pixel grid
  double inlier_m = 0.01;             // a point within this of the plane is on it
  int iterations = 300;               // RANSAC hypotheses
  double min_inlier_fraction = 0.25;  // of the points with depth: less is no table
  std::uint64_t seed = 1;
};

struct TablePlane {
  // Camera frame: normal . p = -distance_m on the plane; the unit normal points to the camera.
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double distance_m = 0;  // from the camera centre
  int points = 0, inliers = 0;
  double rms_m = 0;  // of the inliers' distances
};

// Per pixel, the median of the frames' valid depths (> 0, finite); 0 where fewer than half of
// the frames have one. All frames the same size.
Image<float> MedianDepth(const std::vector<Image<float>>& depth_m);

// Throws Error naming `what` when fewer than 100 pixels have depth or no plane holds
// min_inlier_fraction of them. Same depth and seed: the same plane.
TablePlane FitTablePlane(const Image<float>& depth_m, const CameraIntrinsics& camera,
                         const PlaneFitOptions& options, const std::string& what);

}  // namespace cad2skill::trajectory
