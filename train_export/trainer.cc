#include "train_export/trainer.h"

#include <torch/torch.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/memory.h"
#include "core/temp_files.h"
#include "core/timer.h"
#include "detect/onnx_builder.h"
#include "detect/plots.h"
#include "train_export/torch/loss.h"
#include "train_export/torch/start_weights.h"
#include "train_export/torch/yolo_net.h"

namespace cad2skill::train_export {
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

void ModelScale(const std::string& name, double& width, double& depth) {
  if (name == "n") {
    width = 0.25, depth = 0.33;
  } else if (name == "s") {
    width = 0.5, depth = 0.33;
  } else if (name == "m") {
    width = 0.75, depth = 0.67;
  } else if (name == "t") {
    width = 0.125, depth = 0.33;
  } else {
    throw UsageError("unknown model size '" + name + "': choose n, s, m (or t, tiny, for tests)");
  }
}

namespace {

struct Meta {
  std::vector<std::string> names;
  std::string model;
  int image_size = 0;
  int epoch = -1;  // last finished epoch
  double best_fitness = -1;
  int best_epoch = -1;
  std::int64_t ema_updates = 0;
  std::vector<EpochRecord> records;
};

Json RecordJson(const EpochRecord& r) {
  return {{"epoch", r.epoch},
          {"box_loss", r.box_loss},
          {"cls_loss", r.cls_loss},
          {"dfl_loss", r.dfl_loss},
          {"precision", r.precision},
          {"recall", r.recall},
          {"map50", r.map50},
          {"map50_95", r.map50_95},
          {"lr", r.lr},
          {"seconds", r.seconds},
          {"images_per_second", r.images_per_second},
          {"stages",
           {{"data", r.stages.data},
            {"forward", r.stages.forward},
            {"loss", r.stages.loss},
            {"backward", r.stages.backward},
            {"step", r.stages.step}}},
          {"validate_s", r.validate_s},
          {"validated", r.validated}};
}

EpochRecord RecordFromJson(const Json& j) {
  EpochRecord r;
  r.epoch = j.at("epoch");
  r.box_loss = j.at("box_loss");
  r.cls_loss = j.at("cls_loss");
  r.dfl_loss = j.at("dfl_loss");
  r.precision = j.at("precision");
  r.recall = j.at("recall");
  r.map50 = j.at("map50");
  r.map50_95 = j.at("map50_95");
  r.lr = j.at("lr");
  r.seconds = j.at("seconds");
  r.images_per_second = j.at("images_per_second");
  if (j.contains("stages")) {  // checkpoints written before the split was recorded have none
    const Json& st = j.at("stages");
    r.stages.data = st.at("data");
    r.stages.forward = st.at("forward");
    r.stages.loss = st.at("loss");
    r.stages.backward = st.at("backward");
    r.stages.step = st.at("step");
    r.validate_s = j.at("validate_s");
  }
  r.validated = j.value("validated", true);  // before val_period every epoch was
  return r;
}

std::string MetaJson(const Meta& m) {
  Json records = Json::array();
  for (const auto& r : m.records) records.push_back(RecordJson(r));
  return Json{{"format", "cad2skill.checkpoint/1"},
              {"names", m.names},
              {"model", m.model},
              {"image_size", m.image_size},
              {"epoch", m.epoch},
              {"best_fitness", m.best_fitness},
              {"best_epoch", m.best_epoch},
              {"ema_updates", m.ema_updates},
              {"records", records}}
      .dump();
}

Meta MetaFromJson(const std::string& text, const fs::path& source) {
  Meta m;
  try {
    const Json j = Json::parse(text);
    if (j.at("format") != "cad2skill.checkpoint/1") throw Error("unknown format");
    m.names = j.at("names").get<std::vector<std::string>>();
    m.model = j.at("model");
    m.image_size = j.at("image_size");
    m.epoch = j.at("epoch");
    m.best_fitness = j.at("best_fitness");
    m.best_epoch = j.at("best_epoch");
    m.ema_updates = j.at("ema_updates");
    for (const auto& r : j.at("records")) m.records.push_back(RecordFromJson(r));
  } catch (const std::exception& e) {
    throw Error(source.string() + ": not a cad2skill checkpoint (" + e.what() + ")");
  }
  return m;
}

YoloObb MakeNet(const std::string& model, int num_classes) {
  NetSpec spec;
  spec.num_classes = num_classes;
  ModelScale(model, spec.width, spec.depth);
  return YoloObb(spec);
}

void SaveCheckpoint(const fs::path& path, YoloObb& net, YoloObb& ema, torch::optim::Optimizer& opt,
                    const Meta& meta) {
  torch::serialize::OutputArchive archive, model_archive, ema_archive, opt_archive;
  net->save(model_archive);
  ema->save(ema_archive);
  opt.save(opt_archive);
  archive.write("model", model_archive);
  archive.write("ema", ema_archive);
  archive.write("optimizer", opt_archive);
  archive.write("meta", c10::IValue(MetaJson(meta)));
  const fs::path tmp = path.string() + ".tmp-" + std::to_string(::getpid());
  const TemporaryGuard guard(tmp);  // a stop on SIGINT/SIGTERM removes it
  archive.save_to(tmp.string());
  fs::rename(tmp, path);
}

Meta ReadMeta(torch::serialize::InputArchive& archive, const fs::path& path) {
  c10::IValue v;
  if (!archive.try_read("meta", v) || !v.isString())
    throw Error(path.string() + ": not a cad2skill checkpoint (no metadata)");
  return MetaFromJson(v.toStringRef(), path);
}

torch::serialize::InputArchive OpenCheckpoint(const fs::path& path) {
  if (!fs::exists(path)) throw Error("checkpoint not found: " + path.string());
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    throw Error(path.string() + ": not a cad2skill checkpoint (" + e.what_without_backtrace() +
                ")");
  }
  return archive;
}

void LoadModule(torch::serialize::InputArchive& archive, const std::string& key,
                torch::nn::Module& m, const fs::path& path) {
  torch::serialize::InputArchive sub;
  if (!archive.try_read(key, sub))
    throw Error(path.string() + ": checkpoint has no '" + key + "' weights");
  try {
    m.load(sub);
  } catch (const c10::Error& e) {
    throw Error(path.string() + ": weights do not fit this model (" + e.what_without_backtrace() +
                ")");
  }
}

std::string ExportBytes(YoloObb& net, const std::vector<std::string>& names, int image_size) {
  net->eval();
  detect::YoloGraphSpec spec;
  spec.num_classes = net->spec.num_classes;
  spec.image_size = image_size;
  spec.width = net->spec.width;
  spec.depth = net->spec.depth;
  spec.max_channels = net->spec.max_channels;
  spec.names = names;
  spec.stride_as_row = false;  // full-shape strides: what OpenCV 4.6 runs
  spec.weights = FoldedConvsInGraphOrder(*net);
  return detect::BuildYoloGraph(spec);
}

void EmaUpdate(YoloObb& ema, YoloObb& net, std::int64_t updates) {
  torch::NoGradGuard no_grad;
  const double d = 0.9999 * (1 - std::exp(-static_cast<double>(updates) / 2000.0));
  auto ep = ema->named_parameters(), np = net->named_parameters();
  for (auto& item : np) ep[item.key()].mul_(d).add_(item.value().detach(), 1 - d);
  auto eb = ema->named_buffers(), nb = net->named_buffers();
  for (auto& item : nb) {
    if (item.value().is_floating_point()) {
      eb[item.key()].mul_(d).add_(item.value(), 1 - d);
    } else {
      eb[item.key()].copy_(item.value());
    }
  }
}

void CopyWeights(YoloObb& dst, YoloObb& src) {
  torch::NoGradGuard no_grad;
  auto dp = dst->named_parameters(), sp = src->named_parameters();
  for (auto& item : sp) dp[item.key()].copy_(item.value());
  auto db = dst->named_buffers(), sb = src->named_buffers();
  for (auto& item : sb) db[item.key()].copy_(item.value());
}

void WriteResults(const fs::path& out, const std::vector<EpochRecord>& records) {
  std::string csv =
      "epoch,train/box_loss,train/cls_loss,train/dfl_loss,metrics/precision(B),"
      "metrics/recall(B),metrics/mAP50(B),metrics/mAP50-95(B),lr,seconds,images_per_second,"
      "data_s,forward_s,loss_s,backward_s,step_s,validate_s\n";
  std::vector<double> x, box, cls, dfl, xv, p, r, m50, m5095;
  for (const auto& e : records) {
    // An epoch that was not validated (val_period) leaves its metrics empty.
    const std::string metrics =
        e.validated
            ? fmt::format("{:.5f},{:.5f},{:.5f},{:.5f}", e.precision, e.recall, e.map50, e.map50_95)
            : ",,,";
    csv += fmt::format(
        "{},{:.5f},{:.5f},{:.5f},{},{:.6g},{:.1f},{:.2f},{:.2f},{:.2f},{:.2f},{:.2f},{:.2f},{:.2f}"
        "\n",
        e.epoch + 1, e.box_loss, e.cls_loss, e.dfl_loss, metrics, e.lr, e.seconds,
        e.images_per_second, e.stages.data, e.stages.forward, e.stages.loss, e.stages.backward,
        e.stages.step, e.validate_s);
    x.push_back(e.epoch + 1);
    box.push_back(e.box_loss);
    cls.push_back(e.cls_loss);
    dfl.push_back(e.dfl_loss);
    if (!e.validated) continue;
    xv.push_back(e.epoch + 1);
    p.push_back(e.precision);
    r.push_back(e.recall);
    m50.push_back(e.map50);
    m5095.push_back(e.map50_95);
  }
  WriteFileAtomic(out / "results.csv", csv);
  double top = 0;
  for (const auto* v : {&box, &cls, &dfl})
    for (double y : *v) top = std::max(top, y);
  detect::WriteImageFile(out / "loss.png", detect::PlotLines(x,
                                                             {{"box", box, {255, 0, 0}, 2},
                                                              {"cls", cls, {0, 0, 255}, 2},
                                                              {"dfl", dfl, {0, 160, 0}, 2}},
                                                             "Training loss", "epoch", "loss", 0,
                                                             std::max(top * 1.05, 1e-3)));
  detect::WriteImageFile(out / "metrics.png",
                         detect::PlotLines(xv,
                                           {{"mAP50", m50, {255, 0, 0}, 2},
                                            {"mAP50-95", m5095, {0, 0, 255}, 2},
                                            {"precision", p, {0, 160, 0}, 1},
                                            {"recall", r, {0, 140, 255}, 1}},
                                           "Validation", "epoch", "value", 0, 1));
}

// Batches whose gradients add up to the nominal batch size before each optimizer step.
int Accumulate(const TrainOptions& o) {
  return std::max(static_cast<int>(std::lround(static_cast<double>(o.nbs) / o.batch)), 1);
}

// The training layout of the model and its EMA (after any weights are loaded: a loaded tensor
// comes in the default layout).
void UseTrainingLayout(const TrainOptions& o, YoloObb& net, YoloObb& ema) {
  if (!o.channels_last) return;
  ToChannelsLast(*net);
  ToChannelsLast(*ema);
}

struct OptimizerSetup {
  std::unique_ptr<torch::optim::Optimizer> opt;
  std::string name;
  double lr0 = 0, momentum = 0, warmup_bias_lr = 0.1;
};

// Ultralytics' optimizer choice and its three parameter groups: convolution weights with weight
// decay; batch-norm weights and biases without.
OptimizerSetup MakeOptimizer(YoloObb& net, const TrainOptions& o, int nc, int images) {
  std::vector<torch::Tensor> g_decay, g_bn, g_bias;
  for (auto& item : net->named_parameters()) {
    const std::string& k = item.key();
    if (k.size() >= 5 && k.compare(k.size() - 5, 5, ".bias") == 0) {
      g_bias.push_back(item.value());
    } else if (k.find(".bn.") != std::string::npos) {
      g_bn.push_back(item.value());
    } else {
      g_decay.push_back(item.value());
    }
  }
  const int accumulate = Accumulate(o);
  const double decay = o.weight_decay * o.batch * accumulate / o.nbs;
  OptimizerSetup r;
  r.name = o.optimizer;
  r.lr0 = o.lr0;
  r.momentum = o.momentum;
  const auto iterations =
      static_cast<std::int64_t>(std::ceil(static_cast<double>(images) / std::max(o.batch, o.nbs))) *
      o.epochs;
  if (r.name == "auto") {
    r.name = iterations > 10000 ? "sgd" : "adamw";
    if (r.name == "adamw") {
      r.lr0 = std::round(0.002 * 5 / (4 + nc) * 1e6) / 1e6;
      r.momentum = 0.9;
    } else {
      r.lr0 = 0.01;
      r.momentum = 0.9;
    }
  }
  if (r.name == "adamw") r.warmup_bias_lr = 0.0;
  const double lr0 = r.lr0, momentum = r.momentum;
  if (r.name == "sgd") {
    std::vector<torch::optim::OptimizerParamGroup> groups;
    groups.emplace_back(g_bn, std::make_unique<torch::optim::SGDOptions>(
                                  torch::optim::SGDOptions(lr0).momentum(momentum).nesterov(true)));
    groups.emplace_back(
        g_decay,
        std::make_unique<torch::optim::SGDOptions>(
            torch::optim::SGDOptions(lr0).momentum(momentum).nesterov(true).weight_decay(decay)));
    groups.emplace_back(g_bias,
                        std::make_unique<torch::optim::SGDOptions>(
                            torch::optim::SGDOptions(lr0).momentum(momentum).nesterov(true)));
    r.opt = std::make_unique<torch::optim::SGD>(
        groups, torch::optim::SGDOptions(lr0).momentum(momentum).nesterov(true));
  } else if (r.name == "adamw") {
    std::vector<torch::optim::OptimizerParamGroup> groups;
    const auto betas = std::make_tuple(momentum, 0.999);
    groups.emplace_back(g_bn, std::make_unique<torch::optim::AdamWOptions>(
                                  torch::optim::AdamWOptions(lr0).betas(betas).weight_decay(0.0)));
    groups.emplace_back(g_decay,
                        std::make_unique<torch::optim::AdamWOptions>(
                            torch::optim::AdamWOptions(lr0).betas(betas).weight_decay(decay)));
    groups.emplace_back(g_bias,
                        std::make_unique<torch::optim::AdamWOptions>(
                            torch::optim::AdamWOptions(lr0).betas(betas).weight_decay(0.0)));
    r.opt =
        std::make_unique<torch::optim::AdamW>(groups, torch::optim::AdamWOptions(lr0).betas(betas));
  } else {
    throw UsageError("unknown optimizer '" + o.optimizer + "': choose auto, sgd or adamw");
  }
  return r;
}

// One training batch: forward, loss, backward and, when `step`, clipping, the optimizer step
// and the EMA update. Adds its stages' seconds to `st`.
LossValue TrainBatch(YoloObb& net, YoloObb& ema, torch::optim::Optimizer& opt, Batch& batch,
                     const TrainOptions& o, bool step, std::int64_t& ema_updates,
                     StageSeconds& st) {
  const int S = o.image_size;
  LossGains gains;
  gains.angle = o.angle_gain;
  gains.enlarge_small_boxes = o.enlarge_small_boxes;
  auto t = std::chrono::steady_clock::now();
  auto images = torch::from_blob(batch.images.data(), {batch.size, 3, S, S}, torch::kFloat32);
  if (o.channels_last) images = images.contiguous(torch::MemoryFormat::ChannelsLast);
  // std::array<float, 7> rows are contiguous: one copy, not an indexed write per value.
  const auto targets =
      torch::from_blob(batch.targets.data(), {static_cast<std::int64_t>(batch.targets.size()), 7},
                       torch::kFloat32)
          .clone();
  const auto out = net->forward(images);
  st.forward += SecondsSince(t);
  t = std::chrono::steady_clock::now();
  LossValue loss = ObbLoss(*net, out, targets, S, gains);
  st.loss += SecondsSince(t);
  t = std::chrono::steady_clock::now();
  loss.total.backward();
  st.backward += SecondsSince(t);
  if (step) {
    t = std::chrono::steady_clock::now();
    torch::nn::utils::clip_grad_norm_(net->parameters(), 10.0);
    opt.step();
    opt.zero_grad();
    EmaUpdate(ema, net, ++ema_updates);
    st.step += SecondsSince(t);
  }
  return loss;
}

std::string StagesText(const StageSeconds& s) {
  return fmt::format(
      "waiting for data {:.1f} s, forward {:.1f} s, loss and assignment {:.1f} s, backward {:.1f} "
      "s, step and EMA {:.1f} s",
      s.data, s.forward, s.loss, s.backward, s.step);
}

int SetThreads(const TrainOptions& o) {
  ::setenv("OMP_WAIT_POLICY", "PASSIVE", 0);
  if (!KeepFreedMemory()) log::Warn("train: the allocator keeps returning memory (slower)");
  const int threads = o.threads > 0
                          ? o.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  torch::set_num_threads(threads);
  return threads;
}

}  // namespace

int LoadStartWeights(YoloObbImpl& net, const fs::path& checkpoint, const std::string& model) {
  auto archive = OpenCheckpoint(checkpoint);
  const Meta m = ReadMeta(archive, checkpoint);
  if (m.model != model)
    throw Error(checkpoint.string() + ": a '" + m.model + "' model (" +
                std::to_string(m.names.size()) + " classes) cannot start a '" + model +
                "' model: choose --model " + m.model + " or other weights");
  YoloObb src = MakeNet(m.model, static_cast<int>(m.names.size()));
  LoadModule(archive, "ema", *src, checkpoint);
  torch::NoGradGuard no_grad;
  int fresh = 0;
  const auto copy = [&](const torch::OrderedDict<std::string, torch::Tensor>& from,
                        torch::OrderedDict<std::string, torch::Tensor> to) {
    for (auto& item : to) {
      const torch::Tensor* s = from.find(item.key());
      if (s && s->sizes() == item.value().sizes()) {
        item.value().copy_(*s);
      } else {
        ++fresh;
      }
    }
  };
  copy(src->named_parameters(), net.named_parameters());
  copy(src->named_buffers(), net.named_buffers());
  return fresh;
}

namespace {

// The learning-rate schedule and warm-up (Ultralytics'): a linear decay from lr0 to lr0 * lrf,
// and a warm-up of max(warmup_epochs x batches, 100) iterations that raises the learning rate,
// the SGD momentum and the gradient accumulation to their values. A run shorter than that would
// train at a fraction of its learning rate throughout (a one-epoch run at nearly 0): then the
// warm-up takes the first half of the run.
struct Schedule {
  double lr0 = 0, momentum = 0, warmup_bias_lr = 0;
  int warmup_iters = -1;
  int accumulate = 1;
  bool sgd = false;

  static double Interp(double x, double x0, double x1, double y0, double y1) {
    if (x <= x0) return y0;
    if (x >= x1) return y1;
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
  }

  // Sets iteration `ni`'s learning rates (and SGD momentum) of every parameter group; returns
  // the accumulation (batches per optimizer step) and the last group's learning rate.
  std::pair<int, double> Apply(torch::optim::Optimizer& opt, const TrainOptions& o, int ni,
                               int epoch) const {
    const double lf = (1 - static_cast<double>(epoch) / o.epochs) * (1.0 - o.lrf) + o.lrf;
    int acc = accumulate;
    if (ni <= warmup_iters)
      acc = std::max(1, static_cast<int>(std::lround(
                            Interp(ni, 0, warmup_iters, 1, static_cast<double>(o.nbs) / o.batch))));
    double lr_now = 0;
    auto& groups = opt.param_groups();
    for (std::size_t g = 0; g < groups.size(); ++g) {
      double lr = lr0 * lf;
      if (ni <= warmup_iters)
        lr = Interp(ni, 0, warmup_iters, g == 2 ? warmup_bias_lr : 0.0, lr0 * lf);
      groups[g].options().set_lr(lr);
      if (sgd && ni <= warmup_iters)
        static_cast<torch::optim::SGDOptions&>(groups[g].options())
            .momentum(Interp(ni, 0, warmup_iters, 0.8, momentum));
      lr_now = lr;
    }
    return {acc, lr_now};
  }
};

Schedule MakeSchedule(const OptimizerSetup& setup, const TrainOptions& o, int batches_per_epoch) {
  Schedule s;
  s.lr0 = setup.lr0;
  s.momentum = setup.momentum;
  s.warmup_bias_lr = setup.warmup_bias_lr;
  s.sgd = setup.name == "sgd";
  s.accumulate = Accumulate(o);
  const int total_iters = o.epochs * batches_per_epoch;
  s.warmup_iters =
      o.warmup_epochs > 0
          ? std::max(static_cast<int>(std::lround(o.warmup_epochs * batches_per_epoch)), 100)
          : -1;
  if (s.warmup_iters >= total_iters) {
    s.warmup_iters = total_iters / 2 >= 1 ? total_iters / 2 : -1;
    log::Info("train: {} iterations in all, under the warm-up's; warm-up over the first {}",
              total_iters, std::max(s.warmup_iters, 0));
  }
  return s;
}

// The start of the run: the checkpoint's models and record to resume (its optimizer state is
// read later from the returned archive), or the start weights, or random weights (then the EMA
// starts as a copy).
std::unique_ptr<torch::serialize::InputArchive> StartModels(const TrainOptions& o,
                                                            const fs::path& last, int nc,
                                                            YoloObb& net, YoloObb& ema,
                                                            Meta& meta) {
  std::unique_ptr<torch::serialize::InputArchive> resume_archive;
  if (o.resume) {
    resume_archive = std::make_unique<torch::serialize::InputArchive>(OpenCheckpoint(last));
    const Meta m = ReadMeta(*resume_archive, last);
    if (m.names != meta.names || m.model != o.model || m.image_size != o.image_size)
      throw Error(last.string() + ": was trained with model " + m.model + ", image size " +
                  std::to_string(m.image_size) + " and " + std::to_string(m.names.size()) +
                  " classes; resume with the same --model, --imgsz and data");
    meta = m;
    LoadModule(*resume_archive, "model", *net, last);
    LoadModule(*resume_archive, "ema", *ema, last);
    log::Info("train: resuming {} after epoch {}", last.string(), meta.epoch + 1);
    return resume_archive;
  }
  if (!o.weights.empty()) {
    const int fresh = LoadStartWeights(*net, o.weights, o.model);
    if (fresh == 0) {
      log::Info("train: starting from {}", o.weights.string());
    } else {
      log::Info(
          "train: starting from {}: {} tensors of the class head re-initialised for {} classes",
          o.weights.string(), fresh, nc);
    }
  }
  CopyWeights(ema, net);
  return resume_archive;
}

// One epoch's training batches: the losses' means, the last learning rate, images/s and where
// the seconds went. `last_step` is the iteration of the last optimizer step (carried over).
EpochRecord TrainEpoch(YoloObb& net, YoloObb& ema, torch::optim::Optimizer& opt, TrainDataset& data,
                       const TrainOptions& o, const Schedule& schedule, int epoch,
                       int batches_per_epoch, std::int64_t& ema_updates, int& last_step) {
  const auto t0 = std::chrono::steady_clock::now();
  net->train();
  const bool mosaic = epoch < o.epochs - o.close_mosaic;
  BatchLoader loader(data, o.batch, o.seed, epoch, true, mosaic, o.augment);
  Batch batch;
  double sum_box = 0, sum_cls = 0, sum_dfl = 0, lr_now = 0;
  int seen = 0, images = 0;
  opt.zero_grad();
  StageSeconds stages;
  for (int bi = 0; bi < batches_per_epoch; ++bi) {
    const auto w0 = std::chrono::steady_clock::now();
    if (!loader.Next(batch)) break;
    stages.data += SecondsSince(w0);
    const int ni = bi + batches_per_epoch * epoch;
    const auto [acc, lr] = schedule.Apply(opt, o, ni, epoch);
    lr_now = lr;
    const bool step = ni - last_step >= acc;
    const LossValue loss = TrainBatch(net, ema, opt, batch, o, step, ema_updates, stages);
    if (step) last_step = ni;
    sum_box += loss.box;
    sum_cls += loss.cls;
    sum_dfl += loss.dfl;
    ++seen;
    images += batch.size;
    const double s = SecondsSince(t0);
    log::Info(
        "train: epoch {}/{} batch {}/{} box {:.4f} cls {:.4f} dfl {:.4f} instances {} lr {:.3g} "
        "{:.1f} img/s",
        epoch + 1, o.epochs, bi + 1, batches_per_epoch, sum_box / seen, sum_cls / seen,
        sum_dfl / seen, batch.targets.size(), lr_now, images / s);
  }
  EpochRecord rec;
  rec.epoch = epoch;
  rec.box_loss = seen ? sum_box / seen : 0;
  rec.cls_loss = seen ? sum_cls / seen : 0;
  rec.dfl_loss = seen ? sum_dfl / seen : 0;
  rec.lr = lr_now;
  const double train_s = SecondsSince(t0);
  rec.images_per_second = images / std::max(train_s, 1e-9);
  rec.stages = stages;
  log::Info("train: epoch {} training {:.1f} s ({:.1f} img/s): {}; {} images cached ({} MB)",
            epoch + 1, train_s, rec.images_per_second, StagesText(stages), data.cached_images(),
            data.cached_bytes() >> 20);
  return rec;
}

// Validation of the exported EMA weights `onnx`, through the runtime (the same code as `val`):
// the metrics into `rec`; returns the fitness (without a val split: the lowest training loss).
double ValidateEpoch(const std::string& onnx, const detect::LabelledSet& val_set,
                     const TrainOptions& o, EpochRecord& rec) {
  rec.validated = o.validate && !val_set.images.empty();
  if (!rec.validated) return -rec.box_loss - rec.cls_loss - rec.dfl_loss;
  detect::Detector det = detect::Detector::FromModel(
      detect::OnnxModel::FromBytes(onnx, fmt::format("epoch {} EMA", rec.epoch + 1)));
  detect::DecodeOptions decode;
  decode.conf = 0.01f;
  decode.iou = 0.7;
  const auto report = detect::EvaluateDetector(det, val_set, decode);
  rec.precision = report.metrics.precision;
  rec.recall = report.metrics.recall;
  rec.map50 = report.metrics.map50;
  rec.map50_95 = report.metrics.map50_95;
  return report.metrics.Fitness();
}

}  // namespace

TrainSummary Train(const TrainOptions& o) {
  if (o.data_yaml.empty()) throw UsageError("train needs --data DATA.yaml");
  if (o.out.empty()) throw UsageError("train needs --out runs/NAME");
  if (o.epochs < 1) throw UsageError("--epochs must be at least 1");
  if (o.batch < 1) throw UsageError("--batch must be at least 1");
  if (o.val_period < 1) throw UsageError("--val-period must be at least 1");
  const int threads = SetThreads(o);
  torch::manual_seed(o.seed);
  const auto train_set = detect::ReadDataYaml(o.data_yaml, "train");
  detect::LabelledSet val_set;
  if (o.validate) val_set = detect::ReadDataYaml(o.data_yaml, "val");
  const auto names = train_set.names;
  const int nc = static_cast<int>(names.size());
  if (nc < 1) throw Error(o.data_yaml.string() + ": no class names");
  TrainDataset data(train_set, o.image_size, nc, o.cache_mb << 20);
  {
    const auto p0 = std::chrono::steady_clock::now();
    data.Preload();
    if (o.cache_mb > 0)
      log::Info("train: {} of {} images decoded into memory ({} MB, cap {} MB) in {:.1f} s",
                data.cached_images(), data.size(), data.cached_bytes() >> 20, o.cache_mb,
                SecondsSince(p0));
  }
  fs::create_directories(o.out / "weights");

  Meta meta;
  meta.names = names;
  meta.model = o.model;
  meta.image_size = o.image_size;
  YoloObb net = MakeNet(o.model, nc);
  net->InitBiases(o.image_size);
  YoloObb ema = MakeNet(o.model, nc);
  const fs::path last = o.out / "weights/last.pt", best = o.out / "weights/best.pt";
  const auto resume_archive = StartModels(o, last, nc, net, ema, meta);
  UseTrainingLayout(o, net, ema);

  const int batches_per_epoch = o.max_batches > 0
                                    ? std::min(o.max_batches, (data.size() + o.batch - 1) / o.batch)
                                    : (data.size() + o.batch - 1) / o.batch;
  OptimizerSetup setup = MakeOptimizer(net, o, nc, data.size());
  auto& opt = setup.opt;
  if (resume_archive) {
    torch::serialize::InputArchive sub;
    if (resume_archive->try_read("optimizer", sub)) opt->load(sub);
  }
  log::Info(
      "train: {} model ({} parameters), {} classes, {} train images ({} instances), {} val images, "
      "imgsz {}, batch {}, optimizer {} lr0 {:.6g}, {} torch threads",
      o.model,
      [&] {
        std::int64_t n = 0;
        for (const auto& p : net->parameters()) n += p.numel();
        return n;
      }(),
      nc, data.size(), data.instances(), val_set.images.size(), o.image_size, o.batch, setup.name,
      setup.lr0, threads);
  const Schedule schedule = MakeSchedule(setup, o, batches_per_epoch);

  TrainSummary summary;
  summary.best_fitness = meta.best_fitness;
  summary.best_epoch = meta.best_epoch;
  summary.epochs = meta.records;
  std::int64_t ema_updates = meta.ema_updates;
  int last_step = -1;
  for (int epoch = meta.epoch + 1; epoch < o.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    EpochRecord rec = TrainEpoch(net, ema, *opt, data, o, schedule, epoch, batches_per_epoch,
                                 ema_updates, last_step);
    const auto v0 = std::chrono::steady_clock::now();
    const std::string onnx = ExportBytes(ema, names, o.image_size);
    // Every val_period-th epoch and the last compete for the best checkpoint.
    const bool scored = (epoch + 1) % o.val_period == 0 || epoch + 1 == o.epochs;
    const double fitness = scored ? ValidateEpoch(onnx, val_set, o, rec) : 0;
    rec.validate_s = SecondsSince(v0);
    rec.seconds = SecondsSince(t0);
    summary.epochs.push_back(rec);
    meta.records = summary.epochs;
    meta.epoch = epoch;
    meta.ema_updates = ema_updates;
    const bool is_best = scored && fitness > summary.best_fitness;
    if (is_best) {
      summary.best_fitness = fitness;
      summary.best_epoch = epoch;
    }
    meta.best_fitness = summary.best_fitness;
    meta.best_epoch = summary.best_epoch;
    SaveCheckpoint(last, net, ema, *opt, meta);
    WriteFileAtomic(o.out / "last.onnx", onnx);
    if (is_best) {
      const fs::path tmp = best.string() + ".tmp-" + std::to_string(::getpid());
      const TemporaryGuard guard(tmp);
      fs::copy_file(last, tmp, fs::copy_options::overwrite_existing);
      fs::rename(tmp, best);
      WriteFileAtomic(o.out / "best.onnx", onnx);
    }
    WriteResults(o.out, summary.epochs);
    log::Info(
        "train: epoch {}/{} done in {:.1f} s ({:.1f} img/s): box {:.4f} cls {:.4f} dfl {:.4f} | "
        "{}{}",
        epoch + 1, o.epochs, rec.seconds, rec.images_per_second, rec.box_loss, rec.cls_loss,
        rec.dfl_loss,
        rec.validated ? fmt::format("P {:.3f} R {:.3f} mAP50 {:.3f} mAP50-95 {:.3f}", rec.precision,
                                    rec.recall, rec.map50, rec.map50_95)
                      : std::string(scored ? "no val split" : "not validated (val_period)"),
        is_best ? " (best)" : "");
  }
  summary.best_onnx = o.out / "best.onnx";
  summary.last_checkpoint = last;
  summary.best_checkpoint = best;
  return summary;
}

void ExportCheckpoint(const fs::path& checkpoint, const fs::path& onnx) {
  auto archive = OpenCheckpoint(checkpoint);
  const Meta meta = ReadMeta(archive, checkpoint);
  YoloObb net = MakeNet(meta.model, static_cast<int>(meta.names.size()));
  LoadModule(archive, "ema", *net, checkpoint);
  WriteFileAtomic(onnx, ExportBytes(net, meta.names, meta.image_size));
  log::Info("export: {} ({} model, {} classes, {}x{}) -> {}", checkpoint.string(), meta.model,
            meta.names.size(), meta.image_size, meta.image_size, onnx.string());
}

void WriteStartWeights(const fs::path& checkpoint, const fs::path& out) {
  auto archive = OpenCheckpoint(checkpoint);
  Meta meta = ReadMeta(archive, checkpoint);
  meta.records.clear();  // they carry timings: same weights, same bytes
  YoloObb net = MakeNet(meta.model, static_cast<int>(meta.names.size()));
  LoadModule(archive, "ema", *net, checkpoint);
  torch::serialize::OutputArchive o, ema_archive;
  net->save(ema_archive);
  o.write("ema", ema_archive);
  o.write("meta", c10::IValue(MetaJson(meta)));
  const fs::path tmp = out.string() + ".tmp-" + std::to_string(::getpid());
  const TemporaryGuard guard(tmp);
  o.save_to(tmp.string());
  fs::rename(tmp, out);
  log::Info("export: {} ({} model, {} classes): EMA weights -> {}", checkpoint.string(), meta.model,
            meta.names.size(), out.string());
}

}  // namespace cad2skill::train_export

namespace cad2skill::train_export {

std::vector<SpeedFeed> MeasureTrainingSpeed(const TrainOptions& o, int batches) {
  if (o.data_yaml.empty()) throw UsageError("the speed measurement needs --data DATA.yaml");
  if (batches < 1) throw UsageError("the speed measurement needs at least one batch");
  const int threads = SetThreads(o);
  torch::manual_seed(o.seed);
  const auto set = detect::ReadDataYaml(o.data_yaml, "train");
  const int nc = static_cast<int>(set.names.size());
  if (nc < 1) throw Error(o.data_yaml.string() + ": no class names");
  TrainDataset data(set, o.image_size, nc, o.cache_mb << 20);
  const auto p0 = std::chrono::steady_clock::now();
  data.Preload();
  log::Info("speed: {} of {} images decoded into memory ({} MB) in {:.1f} s; {} torch threads",
            data.cached_images(), data.size(), data.cached_bytes() >> 20, SecondsSince(p0),
            threads);
  YoloObb net = MakeNet(o.model, nc);
  net->InitBiases(o.image_size);
  YoloObb ema = MakeNet(o.model, nc);
  CopyWeights(ema, net);
  UseTrainingLayout(o, net, ema);
  OptimizerSetup setup = MakeOptimizer(net, o, nc, data.size());
  const int accumulate = Accumulate(o);
  net->train();
  std::int64_t ema_updates = 0;
  int counter = 0;
  constexpr int kWarmup = 2;
  // Batches from a loader, a new epoch's loader when one runs out.
  int epoch = 0;
  std::unique_ptr<BatchLoader> loader;
  const auto next = [&](bool mosaic, Batch& b) {
    if (!loader || !loader->Next(b)) {
      loader =
          std::make_unique<BatchLoader>(data, o.batch, o.seed, epoch++, true, mosaic, o.augment);
      if (!loader->Next(b)) throw Error("the training set gives no batch");
    }
  };
  std::vector<SpeedFeed> feeds;
  const auto measure = [&](const std::string& name, const std::function<void(Batch&)>& feed) {
    SpeedFeed f;
    f.name = name;
    Batch b;
    StageSeconds ignored;
    for (int i = 0; i < kWarmup; ++i) {
      feed(b);
      TrainBatch(net, ema, *setup.opt, b, o, ++counter % accumulate == 0, ema_updates, ignored);
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < batches; ++i) {
      const auto w0 = std::chrono::steady_clock::now();
      feed(b);
      f.stages.data += SecondsSince(w0);
      TrainBatch(net, ema, *setup.opt, b, o, ++counter % accumulate == 0, ema_updates, f.stages);
      f.images += b.size;
    }
    f.seconds = SecondsSince(t0);
    log::Info("speed: {}: {:.2f} images/s ({} images in {:.1f} s): {}", name, f.ImagesPerSecond(),
              f.images, f.seconds, StagesText(f.stages));
    feeds.push_back(f);
  };
  // The loop's ceiling: mosaic batches made before timing starts.
  std::vector<Batch> premade(static_cast<std::size_t>(batches + kWarmup));
  for (auto& b : premade) next(true, b);
  std::size_t used = 0;
  measure("pre-made batches", [&](Batch& b) { b = premade[used++]; });
  loader.reset();
  measure("loader, mosaic", [&](Batch& b) { next(true, b); });
  loader.reset();
  measure("loader, no mosaic", [&](Batch& b) { next(false, b); });
  return feeds;
}

}  // namespace cad2skill::train_export
