// Commands of the detector: export, train, detect, val.
#include "cli/commands.h"

#include <cstdio>

#include <fmt/format.h>

#include "cli/flags.h"
#include "core/error.h"
#include "detect/dataset.h"
#include "detect/run.h"
#include "train_export/pretrained.h"
#include "train_export/trainer.h"
#include "train_export/yolo_dataset.h"

namespace cad2skill::cli {

Command ExportCommand() {
  return {"export",
          "export a trained checkpoint as ONNX or as start weights (--weights, by --out's "
          "extension: .onnx or .pt), or convert a BOP dataset to the YOLO-OBB layout (--from bop)",
          [](CLI::App& app) {
            auto from = std::make_shared<std::vector<std::string>>();
            auto weights = std::make_shared<std::filesystem::path>();
            auto out = std::make_shared<std::filesystem::path>();
            auto names = std::make_shared<std::string>();
            auto config = std::make_shared<train_export::LabelConfig>();
            auto seed = std::make_shared<std::uint64_t>(0);
            auto source = std::make_shared<std::string>("visible");
            app.add_option("--weights", *weights,
                           "checkpoint (weights/best.pt) to write as ONNX (--out X.onnx) or as "
                           "start weights for train --weights (--out X.pt: EMA weights only)");
            app.add_option("--from", *from, "input format and folder: bop BOP_DIR")->expected(2);
            app.add_option("--out", *out, "ONNX file (--weights) or dataset folder (--from)")
                ->required();
            app.add_option("--names", *names,
                           "class names by obj_id (1, 2, ...), comma-separated (default: "
                           "obj_NNNNNN)");
            app.add_option("--val-fraction", config->val_fraction, "share of scenes for val")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--seed", *seed, "seed of the scene split")->capture_default_str();
            app.add_option("--obb-source", *source, "visible or full (mask)")
                ->check(CLI::IsMember({"visible", "full"}));
            app.add_flag("--dota", config->dota, "also write DOTA labels");
            return [=] {
              if (!weights->empty()) {
                if (!from->empty()) throw UsageError("give either --weights or --from, not both");
                if (out->extension() == ".pt") {
                  train_export::WriteStartWeights(*weights, *out);
                } else if (out->extension() == ".onnx") {
                  train_export::ExportCheckpoint(*weights, *out);
                } else {
                  throw UsageError(
                      "export --weights: --out must end in .onnx (the detector) or "
                      ".pt (start weights), got '" +
                      out->string() + "'");
                }
                std::printf("%s\n", out->c_str());
                return;
              }
              if (from->empty()) throw UsageError("export needs --weights CKPT or --from bop DIR");
              const std::string format = from->at(0), dir = from->at(1);
              if (format != "bop") {
                throw UsageError("--from: only 'bop' is supported, got '" + format + "'");
              }
              config->source = *source == "full" ? train_export::ObbSource::kFullMask
                                                 : train_export::ObbSource::kVisibleMask;
              const auto s =
                  train_export::ExportFromBop(dir, *out, SplitList(*names, ','), *config, *seed);
              std::printf("%d scene(s): %d train and %d val image(s); %s/data.yaml\n", s.scenes,
                          s.train_images, s.val_images, out->c_str());
            };
          }};
}

Command TrainCommand() {
  return {"train", "train a YOLOv8-OBB detector (libtorch, CPU) and export best.onnx",
          [](CLI::App& app) {
            auto o = std::make_shared<train_export::TrainOptions>();
            auto data = std::make_shared<std::string>();
            auto out = std::make_shared<std::string>();
            auto weights = std::make_shared<std::string>("auto");
            app.add_option("--data", *data, "Ultralytics data.yaml")->required();
            app.add_option("--out", *out, "run folder (runs/NAME)")->required();
            app.add_option("--epochs", o->epochs, "epochs")
                ->check(CLI::Range(1, 100000))
                ->capture_default_str();
            app.add_option("--imgsz", o->image_size, "square input size, a multiple of 32")
                ->check(CLI::Range(32, 4096))
                ->capture_default_str();
            app.add_option("--batch", o->batch, "batch size")
                ->check(CLI::Range(1, 4096))
                ->capture_default_str();
            app.add_option("--model", o->model, "size: n, s, m (t: tiny)")
                ->check(CLI::IsMember({"n", "s", "m", "t"}))
                ->capture_default_str();
            app.add_option("--weights", *weights,
                           "start: auto (the shipped pretrained weights when there are some for "
                           "--model, else random), pretrained, none, or one of our checkpoints")
                ->capture_default_str();
            app.add_flag("--resume", o->resume, "continue OUT/weights/last.pt");
            app.add_option("--seed", o->seed, "seed")->capture_default_str();
            app.add_option("--optimizer", o->optimizer, "auto, sgd or adamw")
                ->check(CLI::IsMember({"auto", "sgd", "adamw"}))
                ->capture_default_str();
            app.add_option("--lr0", o->lr0, "initial learning rate (sgd/adamw)")
                ->check(FiniteRange(1e-9, 10))
                ->capture_default_str();
            app.add_option("--nbs", o->nbs,
                           "nominal batch: gradients of batches add up to it before each "
                           "optimizer step (64 as Ultralytics; at most --batch: a step each batch)")
                ->check(CLI::Range(1, 4096))
                ->capture_default_str();
            app.add_option("--val-period", o->val_period,
                           "validate every N-th epoch and the last (1: every epoch)")
                ->check(CLI::Range(1, 100000))
                ->capture_default_str();
            app.add_option("--close-mosaic", o->close_mosaic, "last epochs without mosaic")
                ->check(CLI::Range(0, 100000))
                ->capture_default_str();
            app.add_option("--mosaic", o->augment.mosaic, "mosaic probability")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--degrees", o->augment.degrees, "random rotation (degrees)")
                ->check(FiniteRange(0, 180))
                ->capture_default_str();
            app.add_option("--fliplr", o->augment.fliplr, "horizontal flip probability")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--flipud", o->augment.flipud, "vertical flip probability")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--max-batches", o->max_batches, "batches per epoch at most (0: all)")
                ->check(CLI::Range(0, 1000000000));
            app.add_option("--threads", o->threads, "torch threads (0: all cores)")
                ->check(CLI::Range(0, 1024));
            app.add_option("--cache-mb", o->cache_mb,
                           "decoded training images kept in memory up to this many MB (0: none)")
                ->check(CLI::Range(0, 1 << 24))
                ->capture_default_str();
            app.add_option("--angle-gain", o->angle_gain,
                           "gain of Ultralytics 8.4's angle loss term (0: off, v8's loss)")
                ->check(FiniteRange(0, 1000))
                ->capture_default_str();
            app.add_flag("--enlarge-small-boxes", o->enlarge_small_boxes,
                         "Ultralytics 8.4's assigner rule: boxes under 8 px count as 16 px when "
                         "choosing candidate anchors");
            return [=] {
              o->data_yaml = *data;
              o->out = *out;
              o->weights = train_export::ResolveStartWeights(*weights, o->model);
              const auto s = train_export::Train(*o);
              const auto& e = s.epochs.empty() ? train_export::EpochRecord{} : s.epochs.back();
              fmt::print("{} epoch(s); best epoch {}; last: mAP50 {:.3f} mAP50-95 {:.3f}; {}\n",
                         s.epochs.size(), s.best_epoch + 1, e.map50, e.map50_95,
                         s.best_onnx.string());
            };
          }};
}

Command DetectCommand() {
  return {"detect", "run a YOLOv8(-OBB) ONNX model on images, folders, globs, videos or recordings",
          [](CLI::App& app) {
            auto o = std::make_shared<detect::DetectRunOptions>();
            auto model = std::make_shared<std::string>();
            auto out = std::make_shared<std::string>("runs/detect");
            auto names = std::make_shared<std::string>();
            auto data = std::make_shared<std::string>();
            auto no_overlays = std::make_shared<bool>(false);
            app.add_option("--model", *model, "ONNX model file")->required();
            app.add_option("SOURCE", o->sources,
                           "image, folder, glob ('dir/*.png'), video or recording folder")
                ->required();
            app.add_option("--out", *out, "output folder")->capture_default_str();
            app.add_option("--conf", o->decode.conf, "confidence threshold (strictly above)")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--iou", o->decode.iou, "NMS IoU threshold (probiou)")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--max-det", o->decode.max_det, "detections per frame at most")
                ->check(CLI::Range(1, 100000))
                ->capture_default_str();
            app.add_option("--names", *names, "class names a,b,c when the model has none");
            app.add_option("--data", *data, "data.yaml to take class names from");
            app.add_option("--threads", o->threads, "OpenCV threads (0: all cores)");
            app.add_flag("--no-overlays", *no_overlays, "skip drawing overlay images/videos");
            return [=] {
              o->model = *model;
              o->out = *out;
              o->names = SplitList(*names, ',');
              if (o->names.empty() && !data->empty())
                o->names = detect::ReadNamesFromDataYaml(*data);
              o->overlays = !*no_overlays;
              const auto s = detect::RunDetect(*o);
              fmt::print("{} frame(s), {} detection(s), {:.1f} ms/frame -> {}\n", s.frames,
                         s.detections, s.ms_per_frame, *out);
            };
          }};
}

Command ValCommand() {
  return {"val", "score a model (or saved predictions) on labelled frames like `yolo val`",
          [](CLI::App& app) {
            auto o = std::make_shared<detect::ValidateRunOptions>();
            auto model = std::make_shared<std::string>();
            auto data = std::make_shared<std::string>();
            auto images = std::make_shared<std::string>();
            auto labels = std::make_shared<std::string>();
            auto predictions = std::make_shared<std::string>();
            auto out = std::make_shared<std::string>("runs/val");
            auto names = std::make_shared<std::string>();
            auto iou_kind = std::make_shared<std::string>("probiou");
            app.add_option("--model", *model, "ONNX model file");
            app.add_option("--data", *data, "Ultralytics data.yaml");
            app.add_option("--split", o->split, "split key of data.yaml")->capture_default_str();
            app.add_option("--images", *images, "folder of images (with --labels)");
            app.add_option("--labels", *labels, "folder of YOLO-OBB label files");
            app.add_option("--predictions", *predictions,
                           "folder of saved predictions (class x1 y1 ... x4 y4 conf) to score");
            app.add_option("--out", *out, "output folder")->capture_default_str();
            app.add_option("--names", *names, "class names a,b,c");
            app.add_option("--conf", o->conf, "confidence threshold")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--nms-iou", o->iou, "NMS IoU threshold")
                ->check(FiniteRange(0, 1))
                ->capture_default_str();
            app.add_option("--max-det", o->max_det, "detections per image")
                ->check(CLI::Range(1, 100000))
                ->capture_default_str();
            app.add_option("--iou", *iou_kind,
                           "matching IoU: probiou (Ultralytics), or polygon to add DOTA-style "
                           "polygon-IoU metrics")
                ->check(CLI::IsMember({"probiou", "polygon"}))
                ->capture_default_str();
            app.add_flag("--save-predictions", o->save_predictions,
                         "write each image's predictions as txt");
            app.add_option("--threads", o->threads, "OpenCV threads (0: all cores)");
            return [=] {
              o->model = *model;
              o->data_yaml = *data;
              o->images = *images;
              o->labels = *labels;
              o->predictions = *predictions;
              o->out = *out;
              o->names = SplitList(*names, ',');
              o->polygon = *iou_kind == "polygon";
              const auto r = detect::RunValidation(*o);
              std::fputs(r.table.c_str(), stdout);
              std::fputs(r.size_table.c_str(), stdout);
              if (r.polygon) {
                std::fputs("polygon IoU:\n", stdout);
                std::fputs(detect::FormatMetricsTable(*r.polygon).c_str(), stdout);
              }
              fmt::print("{:.1f} ms/image; results in {}\n", r.ms_per_image, *out);
            };
          }};
}

}  // namespace cad2skill::cli
