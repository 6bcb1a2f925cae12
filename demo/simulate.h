// `simulate-demo`: a timeline rendered frame by frame with the rasterizer into a recording
// (recording/recording.h) plus ground truth under truth/ (docs/recording-format.md).
#pragma once

#include <filesystem>
#include <string>

#include "demo/demo_config.h"

namespace cad2skill::demo {

struct SimulateOptions {
  std::filesystem::path out;
  int width = 0, height = 0;  // 0: camera.width / height (intrinsics scaled to a new size)
  int first_frame = 0;        // render frames [first_frame, end_frame); end 0: to the last
  int end_frame = 0;
  bool progress = false;
  std::string renderer;  // "": look.renderer; raster or pathtrace
};

struct SimulateSummary {
  int frames = 0;   // in the demonstration
  int written = 0;  // rendered by this run
  int skipped = 0;  // already there (resumed run)
  double duration_s = 0;
  double seconds_timeline = 0, seconds_render = 0, seconds_sensor = 0, seconds_write = 0;
  // Over the frames this run rendered: valid depth readings inside the hand's and the objects'
  // visible masks (NaN when none were rendered).
  double hand_depth_valid = 0, object_depth_valid = 0;
};

// Throws Error (bad config, a box that cannot hold the pieces, a camera that does not see the
// boxes, an output folder holding another demo).
SimulateSummary SimulateDemo(const DemoConfig& config, const SimulateOptions& options);

}  // namespace cad2skill::demo
