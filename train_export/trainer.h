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
  // Validate every `val_period`-th epoch and the last one (1: every epoch). The best checkpoint
  // is chosen among the validated epochs; the others' metrics stay empty in results.csv.
  int val_period = 1;
  int threads = 0;              // 0: all cores
  int max_batches = 0;          // per epoch, 0 = all (tests and smoke runs)
  std::size_t cache_mb = 4096;  // decoded training images kept in memory up to this (0: none)
  // Ultralytics 8.4's additions to v8's OBB loss (docs/training.md): the angle term's gain (0:
  // off) and small boxes widened to 16 px for the assigner's candidate test.
  double angle_gain = 0.0;
  bool channels_last = true;  // the convolutions' memory layout (measured in docs/training.md)
  bool enlarge_small_boxes = false;
};

// Where the seconds of training batches went.
struct StageSeconds {
  double data = 0;      // waiting for the loader's next batch
  double forward = 0;   // the network's forward pass
  double loss = 0;      // assignment and loss
  double backward = 0;  // back-propagation
  double step = 0;      // gradient clipping, optimizer step, EMA update
  double Total() const { return data + forward + loss + backward + step; }
};

struct EpochRecord {
  int epoch = 0;
  double box_loss = 0, cls_loss = 0, dfl_loss = 0;
  double precision = 0, recall = 0, map50 = 0, map50_95 = 0;
  double lr = 0, seconds = 0, images_per_second = 0;
  StageSeconds stages;     // of the epoch's training batches
  double validate_s = 0;   // export + validation of the EMA weights
  bool validated = false;  // the metrics were measured this epoch (ValidateEpoch sets it)
};

struct TrainSummary {
  std::vector<EpochRecord> epochs;
  double best_fitness = -1;
  int best_epoch = -1;
  std::filesystem::path best_onnx, last_checkpoint, best_checkpoint;
};

TrainSummary Train(const TrainOptions& options);

// Training throughput on `options`' data and model, in three feeds of `batches` batches each
// (after two warm-up batches): batches made before timing starts (the loop's own ceiling), the
// loader with mosaic, and the loader without. Same step as `Train` (forward, loss, backward,
// accumulated optimizer steps, EMA), no validation, nothing written.
struct SpeedFeed {
  std::string name;
  int images = 0;
  double seconds = 0;
  StageSeconds stages;
  double ImagesPerSecond() const { return seconds > 0 ? images / seconds : 0; }
};
std::vector<SpeedFeed> MeasureTrainingSpeed(const TrainOptions& options, int batches);

// Writes the ONNX graph of a checkpoint (its EMA weights, batch norm folded).
void ExportCheckpoint(const std::filesystem::path& checkpoint, const std::filesystem::path& onnx);

// Writes a checkpoint's EMA weights and metadata only (no optimizer state, no raw training
// weights: a quarter of the checkpoint's bytes), as a start file for `train --weights`.
void WriteStartWeights(const std::filesystem::path& checkpoint, const std::filesystem::path& out);

// Model sizes as Ultralytics' scales: width and depth multipliers.
void ModelScale(const std::string& name, double& width, double& depth);

}  // namespace cad2skill::train_export
