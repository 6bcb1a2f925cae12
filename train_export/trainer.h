// Trains a YOLOv8-OBB detector in C++ (libtorch, CPU) on any Ultralytics OBB dataset and
// exports it as the ONNX contract the detector runtime runs. No torch types in this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "detect/run.h"
#include "train_export/train_data.h"

namespace cad2skill::train_export {

struct TrainOptions {
  std::filesystem::path data_yaml;
  std::filesystem::path out;  // runs/NAME
  int epochs = 100;
  int image_size = 640;
  int batch = 16;
  std::string model = "n";        // n, s, m; t (tiny) for tests
  std::filesystem::path weights;  // our checkpoint to fine-tune from
  bool resume = false;            // continue out/weights/last.pt
  std::uint64_t seed = 0;
  std::string optimizer = "auto";  // auto (AdamW under 10k iterations, else SGD), sgd, adamw
  double lr0 = 0.01, lrf = 0.01, momentum = 0.937, weight_decay = 5e-4;
  double warmup_epochs = 3.0;
  int close_mosaic = 10;  // last epochs without mosaic
  int nbs = 64;           // nominal batch size (gradient accumulation)
  AugmentOptions augment;
  bool validate = true;
  int threads = 0;      // 0: all cores
  int max_batches = 0;  // per epoch, 0 = all (tests and smoke runs)
};

struct EpochRecord {
  int epoch = 0;
  double box_loss = 0, cls_loss = 0, dfl_loss = 0;
  double precision = 0, recall = 0, map50 = 0, map50_95 = 0;
  double lr = 0, seconds = 0, images_per_second = 0;
};

struct TrainSummary {
  std::vector<EpochRecord> epochs;
  double best_fitness = -1;
  int best_epoch = -1;
  std::filesystem::path best_onnx, last_checkpoint, best_checkpoint;
};

TrainSummary Train(const TrainOptions& options);

// Writes the ONNX graph of a checkpoint (its EMA weights, batch norm folded).
void ExportCheckpoint(const std::filesystem::path& checkpoint, const std::filesystem::path& onnx);

// Model sizes as Ultralytics' scales: width and depth multipliers.
void ModelScale(const std::string& name, double& width, double& depth);

}  // namespace cad2skill::train_export
