// `cad2skill pipeline`: CAD files and a demonstration to a robot program in one run. Stages, each
// in its own folder under the run:
//   generate  dataset/   the YOLO-OBB dataset from the CAD objects and the proxy hand
//   train     train/     the libtorch YOLOv8-OBB trainer; train/weights/best.onnx
//   validate  validate/  `val` on the held-out split: metrics.json, PR curves, confusion matrix
//   demo      demo/      the recording: the user's (--recording) or a simulated one
//   imitate   imitate/   detections by the trained model, trajectories, segmentation, DMPs, task
//   plan      plan/      the task adapted to new object positions: waypoints.csv, program.script
//   report    report/    index.html (static) and summary.md
// A stage whose inputs and config are unchanged is skipped on a re-run: each writes
// STAGE/stage.json with its key (a hash of its settings and of its inputs' keys) last, so an
// interrupted stage runs again (generate and demo resume their finished scenes and frames).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dataset/generate.h"
#include "pipeline/stage.h"
#include "train_export/trainer.h"

namespace cad2skill::pipeline {

struct PipelineConfig {
  std::filesystem::path objects;         // project config of the CAD objects (configs/paper.yaml)
  std::vector<std::string> objects_set;  // overrides of that config (key=value)
  bool hand = true;                      // add the proxy hand as a class
  int hand_instances = 2;                // per scene
  // Without the hand class: the proxy hand and a sleeved forearm as unlabelled distractors, this
  // many of each per scene (skin and sleeve colours drawn as the demonstration draws them), so
  // the detector sees the hand it will meet as background; -1: 1 without `hand`, else 0.
  int hand_distractors = -1;
  // The sleeved forearm's piece alone, as an unlabelled distractor, this many per scene: the
  // demonstration's hand comes with one, labelled or not; -1: `hand_distractors` without
  // `hand`, else 1.
  int sleeve_distractors = -1;

  // The generate stage's options as `generate` takes them (the run sets `out` and `progress`).
  dataset::GenerateOptions generate = [] {
    dataset::GenerateOptions g;
    g.scenes = 24;
    g.render = {/*views=*/25, /*spp=*/0, /*renderer=*/"raster", /*width=*/320, /*height=*/240};
    return g;
  }();
  // The train stage's options as `train` takes them (the run sets the data, the output folder
  // and the start weights).
  train_export::TrainOptions train = [] {
    train_export::TrainOptions t;
    t.epochs = 10;
    t.image_size = 320;
    t.close_mosaic = 2;
    return t;
  }();
  // Start: auto (the shipped pretrained weights for `train.model` when there are some),
  // pretrained, none, or a checkpoint path (relative to the config); train_export/pretrained.h.
  std::string train_weights = "auto";
  struct Validate {
    double conf = 0.01;
  } validate;
  struct Demo {
    std::filesystem::path config;  // demonstration config (configs/demo_paper.yaml)
    std::vector<std::string> set;  // its overrides
    std::string camera = "front";
    int width = 640, height = 360;
    std::uint64_t seed = 1;
  } demo;
  struct Imitate {
    std::filesystem::path config;      // optional: an `imitate:` config (robot_from_camera, ...)
    std::string detections = "model";  // or "truth": a simulated recording's labels
    double confidence = 0.25;
    double drop_detections = 0;
    std::vector<std::string> fixtures;  // objects that never move (the boxes)
    // Where the hand comes from: auto (the RGB-D foreground tracker, no model), none (the
    // trained model's `hand` class: needs pipeline.hand), or a YOLO ONNX model with a hand class
    // (e.g. one trained on real hands). Empty: none with pipeline.hand, else auto.
    std::string hand;
    std::filesystem::path hand_model;  // the model when `hand` names a file (resolved)
    std::string hand_class = "hand";
  } imitate;
  struct Plan {
    Eigen::Vector3d start{0.3, -0.2, 0.3};   // the end effector's start, robot frame
    Eigen::Vector3d shift{0.05, 0.03, 0.0};  // new object positions: each initial one plus this
  } plan;

  std::string source, resolved_yaml;
};

// Reads a `pipeline:` section; paths are relative to the file. Throws ConfigError listing every
// violation.
PipelineConfig LoadPipelineConfig(const std::filesystem::path& file,
                                  const std::vector<std::string>& overrides = {});

extern const std::vector<std::string> kStages;  // in order

struct PipelineOptions {
  std::filesystem::path out;        // runs/NAME
  std::filesystem::path recording;  // the user's recording; empty: simulate one
  std::string from, until;          // run only stages from..until (names of kStages)
  // Generation split over processes (a cluster array, docs/cluster.md): `--shard I/N`, or the
  // array index from the environment (ResolveShard). With N > 1 only this shard's scenes of the
  // generate stage are made; a later run without a shard finds them done, finalizes the dataset
  // and goes on.
  std::string shard;
  int shard_count = 0;
  bool progress = false;
};

struct PipelineSummary {
  std::vector<StageRecord> stages;
  std::filesystem::path report_html, report_md;
};

// Throws Error for a stage that needs an earlier one which has not run (with --from), naming it.
PipelineSummary RunPipeline(const PipelineConfig& config, const PipelineOptions& options);

}  // namespace cad2skill::pipeline
