// The pipeline's report: runs/NAME/report/index.html, one static page (no network, the images
// copied beside it) with the dataset's statistics and sample images, the training curves, the
// validation table (P, R, mAP50, mAP50-95 per class, as Ultralytics prints and the paper's
// Table 3) with PR curves, the demonstration's detection rates per class (Table 4), trajectory,
// segmentation and DMP plots, the skill sequence, the planned waypoints and the time of every
// stage; and runs/NAME/report/summary.md, the same tables for terminals and CI logs. Sections
// whose stage has not run say so.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/pipeline.h"

namespace cad2skill::pipeline {

struct ReportInputs {
  std::filesystem::path run;
  std::vector<StageRecord> stages;
  std::filesystem::path recording;
  bool simulated = true;
};

struct ReportFiles {
  std::filesystem::path html, markdown;
};

ReportFiles WriteReport(const ReportInputs& inputs);

// A JSON file's contents; null when it is missing or not JSON (the report and the stage keys
// read what earlier stages wrote, which may not exist yet).
nlohmann::json ReadJsonIfPresent(const std::filesystem::path& file);

}  // namespace cad2skill::pipeline
