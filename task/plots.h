// PNG plots of an imitation (the paper's Figures 11 and 13-16): trajectories over time, each
// object's segmentation coloured by mixture component with grasp and release marked, and each
// skill's demonstration, reproduction and adaptation to a shifted goal.
#pragma once

#include <filesystem>
#include <vector>

#include "task/imitate.h"

namespace cad2skill::task {

// Writes plots/trajectories.png, plots/segmentation_NAME.png and plots/dmp_NAME_{reach,move}.png
// under `out`; returns the files written.
std::vector<std::filesystem::path> WriteImitationPlots(const ImitateResult& result,
                                                       const std::filesystem::path& out);

}  // namespace cad2skill::task
