#include "pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <functional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "assets/primitives.h"
#include "core/color.h"
#include "core/config.h"
#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/sha256.h"
#include "core/timer.h"
#include "core/version.h"
#include "dataset/generate.h"
#include "dataset/project_config.h"
#include "demo/demo_config.h"
#include "demo/simulate.h"
#include "demo/timeline.h"
#include "detect/dataset.h"
#include "detect/run.h"
#include "pipeline/report.h"
#include "pipeline/stage.h"
#include "task/imitate.h"
#include "task/task_model.h"
#include "train_export/pretrained.h"
#include "train_export/trainer.h"

namespace cad2skill::pipeline {
namespace fs = std::filesystem;

const std::vector<std::string> kStages = {"generate", "train", "validate", "demo",
                                          "imitate",  "plan",  "report"};

PipelineConfig LoadPipelineConfig(const fs::path& file, const std::vector<std::string>& overrides) {
  ConfigDocument doc = ConfigDocument::LoadFile(file, overrides);
  ConfigNode root = doc.Root();
  PipelineConfig c;
  auto p = root.Map("pipeline");
  p.ReadPath("objects", &c.objects);
  if (c.objects.empty())
    p.Fail("objects", "is required (the CAD objects' config, e.g. paper.yaml)");
  if (p.Has("objects_set")) p.Read("objects_set", &c.objects_set, {});
  p.Read("hand", &c.hand);
  p.Read("hand_instances", &c.hand_instances, Range::Closed(1, 20));
  p.Read("hand_distractors", &c.hand_distractors, Range::Closed(0, 20));
  if (c.hand && c.hand_distractors > 0)
    p.Fail("hand_distractors",
           "the hand is a class (pipeline.hand: true): it cannot also be a distractor");
  if (c.hand_distractors < 0) c.hand_distractors = c.hand ? 0 : 1;
  p.Read("sleeve_distractors", &c.sleeve_distractors, Range::Closed(0, 20));
  if (c.sleeve_distractors < 0) c.sleeve_distractors = c.hand ? 1 : c.hand_distractors;
  {
    auto g = p.Map("generate");
    g.Read("scenes", &c.generate.scenes, Range::Closed(1, 1000000));
    g.Read("views", &c.generate.render.views, Range::Closed(1, 1000));
    g.Read("width", &c.generate.render.width, Range::Closed(16, 8192));
    g.Read("height", &c.generate.render.height, Range::Closed(16, 8192));
    g.Read("spp", &c.generate.render.spp, Range::Closed(0, 65536));  // 0: render.spp
    g.Read("renderer", &c.generate.render.renderer, {"raster", "pathtrace"});
    g.Finish();
  }
  {
    auto t = p.Map("train");
    t.Read("epochs", &c.train.epochs, Range::Closed(1, 100000));
    t.Read("imgsz", &c.train.image_size, Range::Closed(32, 4096));
    if (c.train.image_size % 32 != 0) t.Fail("imgsz", "must be a multiple of 32");
    t.Read("batch", &c.train.batch, Range::Closed(1, 4096));
    t.Read("max_batches", &c.train.max_batches, Range::Closed(0, 1 << 30));
    t.Read("close_mosaic", &c.train.close_mosaic, Range::Closed(0, 100000));
    t.Read("val_period", &c.train.val_period, Range::Closed(1, 100000));
    t.Read("nbs", &c.train.nbs, Range::Closed(1, 4096));
    t.Read("threads", &c.train.threads, Range::Closed(0, 1024));
    t.Read("model", &c.train.model, {"n", "s", "m", "t"});
    t.Read("seed", &c.train.seed);
    t.Read("angle_gain", &c.train.angle_gain, Range::Closed(0, 1000));
    t.Read("enlarge_small_boxes", &c.train.enlarge_small_boxes);
    t.Read("weights", &c.train_weights);
    if (c.train_weights != "auto" && c.train_weights != "pretrained" && c.train_weights != "none" &&
        !c.train_weights.empty())
      c.train_weights = (fs::absolute(file).parent_path() / c.train_weights).string();
    t.Finish();
  }
  {
    auto v = p.Map("validate");
    v.Read("conf", &c.validate.conf, Range::Closed(0, 1));
    v.Finish();
  }
  {
    auto d = p.Map("demo");
    d.ReadPath("config", &c.demo.config);
    if (c.demo.config.empty()) d.Fail("config", "is required (e.g. demo_paper.yaml)");
    if (d.Has("set")) d.Read("set", &c.demo.set, {});
    d.Read("camera", &c.demo.camera, {"front", "high", "left", "right", "side", "custom"});
    d.Read("width", &c.demo.width, Range::Closed(16, 8192));
    d.Read("height", &c.demo.height, Range::Closed(16, 8192));
    d.Read("seed", &c.demo.seed);
    d.Finish();
  }
  {
    auto i = p.Map("imitate");
    i.ReadPath("config", &c.imitate.config);
    i.Read("detections", &c.imitate.detections, {"model", "truth"});
    i.Read("confidence", &c.imitate.confidence, Range::Closed(0, 1));
    i.Read("drop_detections", &c.imitate.drop_detections, Range::Closed(0, 1));
    if (i.Has("fixtures")) i.Read("fixtures", &c.imitate.fixtures, {});
    i.Read("hand", &c.imitate.hand);
    if (!c.imitate.hand.empty() && c.imitate.hand != "auto" && c.imitate.hand != "none") {
      i.ReadPath("hand", &c.imitate.hand_model);
    } else if (c.imitate.hand == "none" && !c.hand && c.imitate.detections == "model") {
      i.Fail("hand",
             "none takes the hand from the trained model, but pipeline.hand is false "
             "(no hand class in the dataset); use auto or a hand model");
    }
    if (c.imitate.hand.empty()) c.imitate.hand = c.hand ? "none" : "auto";
    i.Read("hand_class", &c.imitate.hand_class);
    i.Finish();
  }
  {
    auto pl = p.Map("plan");
    pl.Read("start", &c.plan.start);
    pl.Read("shift", &c.plan.shift);
    pl.Finish();
  }
  p.Finish();
  root.Finish();
  doc.ThrowIfErrors();
  c.source = file.string();
  c.resolved_yaml = doc.ResolvedYaml();
  return c;
}

namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

// The skin between the demonstration's light and dark tones, drawn per instance
// (demo::DrawHandColors draws from the same range).
void UseSkinRange(scene::ObjectSpec& spec) {
  spec.color = {demo::kSkinLight[0], demo::kSkinLight[1], demo::kSkinLight[2]};
  spec.color_to = std::array<double, 3>{demo::kSkinDark[0], demo::kSkinDark[1], demo::kSkinDark[2]};
}

// The dataset's project config: the CAD objects (`objects`, as loaded for the stage keys) plus,
// when asked, the proxy hand as a class and the hand and its sleeve as distractors.
dataset::ProjectConfig DatasetConfig(dataset::ProjectConfig project,
                                     const demo::DemoConfig& demo_config, const PipelineConfig& c,
                                     const fs::path& dataset_dir) {
  if (c.hand) {
    const fs::path hand = dataset_dir / "cad" / "hand.obj";
    fs::create_directories(hand.parent_path());
    assets::WriteObj(demo::MakeHandMesh(), hand);
    scene::ObjectSpec spec;
    spec.name = "hand";
    spec.mesh = hand;
    spec.load.unit = assets::Unit::kMetre;
    // The demonstration's skin range: trained on one tone and no sleeve, the detector took the
    // back of the hand for a piece (docs/imitation.md, D5).
    UseSkinRange(spec);
    spec.instances = Distribution::Constant(c.hand_instances);
    project.scene.objects.push_back(spec);
    project.resolved_yaml += fmt::format(
        "# + pipeline: object 'hand' (the demonstration's proxy hand, {} per scene, skin from "
        "{:.3f} {:.3f} {:.3f} to {:.3f} {:.3f} {:.3f})\n",
        c.hand_instances, demo::kSkinLight[0], demo::kSkinLight[1], demo::kSkinLight[2],
        demo::kSkinDark[0], demo::kSkinDark[1], demo::kSkinDark[2]);
    project.hash = HashHex(project.resolved_yaml);
  }
  // The hand the demonstration shows, as background: the hand and its sleeved forearm (a shorter
  // piece of it: a whole arm would not fit the views), in the colour ranges the demonstration
  // draws from (demo::DrawHandColors).
  scene::ObjectSpec h;
  h.name = "hand_distractor";
  h.mesh = dataset_dir / "cad" / "hand_distractor.obj";
  h.load.unit = assets::Unit::kMetre;
  UseSkinRange(h);
  h.instances = Distribution::Constant(c.hand_distractors);
  h.distractor = true;
  scene::ObjectSpec a = h;
  a.name = "sleeve_distractor";
  a.mesh = dataset_dir / "cad" / "sleeve_distractor.obj";
  // Any hue: the range's ends are red at the sleeves' highest saturation and value and at their
  // lowest; the hue is drawn per instance.
  const Eigen::Vector3d bright = HsvToRgb(0, demo::kSleeveSaturation[1], demo::kSleeveValue[1]);
  const Eigen::Vector3d dull = HsvToRgb(0, demo::kSleeveSaturation[0], demo::kSleeveValue[0]);
  a.color = {bright[0], bright[1], bright[2]};
  a.color_to = std::array<double, 3>{dull[0], dull[1], dull[2]};
  a.random_hue = true;
  a.instances = Distribution::Constant(c.sleeve_distractors);
  if (c.hand_distractors > 0 || c.sleeve_distractors > 0)
    fs::create_directories(dataset_dir / "cad");
  if (c.hand_distractors > 0) {
    assets::WriteObj(demo::MakeHandMesh(), h.mesh);
    project.scene.objects.push_back(h);
  }
  if (c.sleeve_distractors > 0) {
    assets::WriteObj(demo::MakeForearmMesh(0.3, demo_config.hand.forearm_width_m, 0.0), a.mesh);
    project.scene.objects.push_back(a);
  }
  if (c.hand_distractors > 0 && c.hand_distractors == c.sleeve_distractors) {
    project.resolved_yaml += fmt::format(
        "# + pipeline: distractors 'hand_distractor' and 'sleeve_distractor' (the proxy hand and a "
        "0.3 m sleeved forearm, {} of each per scene, no class)\n",
        c.hand_distractors);
  } else {
    if (c.hand_distractors > 0)
      project.resolved_yaml += fmt::format(
          "# + pipeline: distractor 'hand_distractor' (the proxy hand, {} per scene, no class)\n",
          c.hand_distractors);
    if (c.sleeve_distractors > 0)
      project.resolved_yaml += fmt::format(
          "# + pipeline: distractor 'sleeve_distractor' (a 0.3 m sleeved forearm, {} per scene, "
          "no class)\n",
          c.sleeve_distractors);
  }
  if (c.hand_distractors > 0 || c.sleeve_distractors > 0)
    project.hash = HashHex(project.resolved_yaml);
  return project;
}

}  // namespace

namespace {

// The run's folders, one per stage, and the recording it imitates.
struct RunPaths {
  fs::path out, dataset, train, validate, demo, imitate, plan;
  fs::path best_onnx;  // the trained detector
  bool simulated = true;
  fs::path recording;  // the simulated demonstration, or --recording
};

RunPaths MakeRunPaths(const PipelineOptions& o) {
  RunPaths p;
  p.out = o.out;
  p.dataset = o.out / "dataset";
  p.train = o.out / "train";
  p.validate = o.out / "validate";
  p.demo = o.out / "demo";
  p.imitate = o.out / "imitate";
  p.plan = o.out / "plan";
  p.best_onnx = p.train / "best.onnx";
  p.simulated = o.recording.empty();
  p.recording = p.simulated ? p.demo / "recording" : fs::absolute(o.recording);
  return p;
}

// --from and --until as stage indices.
StageRange RangeOf(const PipelineOptions& o) {
  const auto index_of = [&](const std::string& name, int fallback) {
    if (name.empty()) return fallback;
    const auto it = std::find(kStages.begin(), kStages.end(), name);
    if (it == kStages.end())
      throw UsageError(
          fmt::format("pipeline: unknown stage '{}' (stages: generate, train, "
                      "validate, demo, imitate, plan, report)",
                      name));
    return static_cast<int>(it - kStages.begin());
  };
  const int from = index_of(o.from, 0);
  const int until = index_of(o.until, static_cast<int>(kStages.size()) - 1);
  if (from > until)
    throw UsageError(fmt::format("pipeline: --from {} comes after --until {}", o.from, o.until));
  return {from, until, o.from};
}

// A recording's identity: its files (a bag, or a folder's files in sorted order) by name, size
// and time, not their content: it can be gigabytes, read again on every run otherwise.
std::string RecordingIdentity(const fs::path& given, const fs::path& recording) {
  if (!fs::exists(given))
    throw Error(fmt::format("pipeline: --recording {}: no such file or folder", given.string()));
  std::vector<fs::path> files;
  if (fs::is_directory(recording)) {
    for (const auto& e : fs::recursive_directory_iterator(recording))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
  } else {
    files.push_back(recording);
  }
  std::string identity = recording.string();
  for (const auto& f : files)
    identity += fmt::format("|{} {} {}", fs::relative(f, recording.parent_path()).string(),
                            fs::file_size(f), fs::last_write_time(f).time_since_epoch().count());
  return identity;
}

// Every stage's key (StageKey): its resolved settings, its inputs' keys and its input files.
struct StageKeys {
  std::string generate, train, validate, demo, imitate, plan;
};

StageKeys MakeStageKeys(const PipelineConfig& c, const PipelineOptions& o, const RunPaths& p,
                        const dataset::ProjectConfig& objects, const std::string& demo_hash,
                        const fs::path& start_weights) {
  StageKeys k;
  std::vector<fs::path> meshes;
  for (const auto& object : objects.scene.objects) meshes.push_back(object.mesh);
  // The sleeves' count is in the key only where it differs from the hands' (the keys of runs
  // made before the sleeves had a count of their own stay the same).
  std::string distractors = "no distractors";
  if (c.hand_distractors > 0 || c.sleeve_distractors > 0) {
    distractors = fmt::format("hand distractors {} {}", c.hand_distractors, demo_hash);
    if (c.sleeve_distractors != c.hand_distractors)
      distractors += fmt::format(" sleeves {}", c.sleeve_distractors);
  }
  k.generate = StageKey(
      "generate",
      {objects.hash, c.hand ? fmt::format("hand {} {}", c.hand_instances, demo_hash) : "no hand",
       distractors,
       fmt::format("{} {} {} {} {} {}", c.generate.scenes, c.generate.render.views,
                   c.generate.render.width, c.generate.render.height, c.generate.render.spp,
                   c.generate.render.renderer)},
      meshes);
  std::vector<fs::path> weights_files;
  if (!start_weights.empty()) weights_files.push_back(start_weights);
  std::string train_text = fmt::format(
      "{} {} {} {} {} {} {} {}", c.train.epochs, c.train.image_size, c.train.batch,
      c.train.max_batches, c.train.close_mosaic, c.train.threads, c.train.model, c.train.seed);
  // Ultralytics 8.4's loss terms, in the key only when on (runs made before them keep theirs).
  if (c.train.angle_gain != 0) train_text += fmt::format(" angle {}", c.train.angle_gain);
  if (c.train.enlarge_small_boxes) train_text += " enlarge small boxes";
  if (c.train.val_period != 1) train_text += fmt::format(" val period {}", c.train.val_period);
  if (c.train.nbs != 64) train_text += fmt::format(" nbs {}", c.train.nbs);
  k.train = StageKey("train",
                     {k.generate, train_text, start_weights.empty() ? "random weights" : "weights"},
                     weights_files);
  k.validate = StageKey("validate", {k.train, fmt::format("{}", c.validate.conf)}, {});
  k.demo = p.simulated
               ? StageKey("demo",
                          {demo_hash, fmt::format("{} {}x{} {}", c.demo.camera, c.demo.width,
                                                  c.demo.height, c.demo.seed)},
                          {})
               : StageKey("recording", {RecordingIdentity(o.recording, p.recording)}, {});
  const std::string imitate_text = c.imitate.config.empty() ? "" : ReadFile(c.imitate.config);
  std::vector<fs::path> hand_model;
  if (!c.imitate.hand_model.empty()) hand_model.push_back(c.imitate.hand_model);
  k.imitate =
      StageKey("imitate",
               {c.imitate.detections == "model" ? k.train : "truth", k.demo,
                fmt::format("{} {} {}", c.imitate.detections, c.imitate.confidence,
                            c.imitate.drop_detections),
                imitate_text, Join(c.imitate.fixtures), c.imitate.hand_class, c.imitate.hand},
               hand_model);
  k.plan = StageKey("plan",
                    {k.imitate, fmt::format("{} {} {} {} {} {}", c.plan.start.x(), c.plan.start.y(),
                                            c.plan.start.z(), c.plan.shift.x(), c.plan.shift.y(),
                                            c.plan.shift.z())},
                    {});
  return k;
}

dataset::GenerateOptions GenerateOptionsOf(const PipelineConfig& c, const RunPaths& p,
                                           bool progress) {
  dataset::GenerateOptions g = c.generate;
  g.out = p.dataset;
  g.progress = progress;
  return g;
}

void TrainStage(const PipelineConfig& c, const RunPaths& p, const fs::path& start_weights) {
  train_export::TrainOptions t = c.train;
  t.data_yaml = p.dataset / "data.yaml";
  t.out = p.train;
  t.weights = start_weights;
  train_export::Train(t);
}

void ValidateStage(const PipelineConfig& c, const RunPaths& p) {
  detect::ValidateRunOptions v;
  v.model = p.best_onnx;
  v.data_yaml = p.dataset / "data.yaml";
  v.split = "val";
  v.out = p.validate;
  v.conf = static_cast<float>(c.validate.conf);
  const auto r = detect::RunValidation(v);
  WriteFileAtomic(p.validate / "table.txt", r.table);
}

// The simulated demonstration (or, with --recording, a note of which recording is imitated).
void DemoStage(const PipelineConfig& c, const RunPaths& p, bool progress) {
  fs::create_directories(p.demo);
  if (!p.simulated) {
    WriteFileAtomic(p.demo / "recording.txt", p.recording.string() + "\n");
    return;
  }
  std::vector<std::string> set = c.demo.set;
  set.push_back("camera.preset=" + c.demo.camera);
  set.push_back("seed=" + std::to_string(c.demo.seed));
  demo::SimulateOptions so;
  so.out = p.recording;
  so.width = c.demo.width;
  so.height = c.demo.height;
  so.progress = progress;
  const auto s = demo::SimulateDemo(demo::LoadDemoConfig(c.demo.config, set), so);
  nlohmann::ordered_json j;
  j["frames"] = s.frames;
  j["duration_s"] = s.duration_s;
  if (s.written > 0) {
    j["hand_depth_valid"] = s.hand_depth_valid;
    j["object_depth_valid"] = s.object_depth_valid;
  }
  WriteFileAtomic(p.demo / "demo_summary.json", j.dump(2) + "\n");
}

void ImitateStage(const PipelineConfig& c, const RunPaths& p) {
  task::ImitateOptions io;
  io.recording = p.recording;
  io.out = p.imitate;
  if (!c.imitate.config.empty()) io.config = task::LoadImitateConfig(c.imitate.config);
  io.config.confidence = static_cast<float>(c.imitate.confidence);
  io.drop_detections = c.imitate.drop_detections;
  io.fixtures = c.imitate.fixtures;
  io.seed = c.demo.seed;
  if (c.imitate.detections == "truth") {
    io.detections = p.recording / "truth" / "labels";
    io.names = detect::ReadNamesFromDataYaml(p.recording / "truth" / "data.yaml");
  } else {
    io.objects_model = p.best_onnx;
  }
  io.hand = c.imitate.hand_model.empty() ? c.imitate.hand : c.imitate.hand_model.string();
  io.hand_class = c.imitate.hand_class;
  const auto r = task::RunImitation(io);
  const fs::path events = p.recording / "truth" / "events.json";
  if (p.simulated && fs::exists(events)) task::WriteTruthEvaluation(r, events, p.imitate);
}

// The task replayed from plan.start with every object moved by plan.shift.
void PlanStage(const PipelineConfig& c, const RunPaths& p) {
  const auto task = task::TaskModel::FromJson(ReadFile(p.imitate / "task.json"),
                                              (p.imitate / "task.json").string());
  std::map<std::string, Eigen::Vector3d> moved;
  nlohmann::ordered_json j;
  j["start"] = {c.plan.start.x(), c.plan.start.y(), c.plan.start.z()};
  for (const auto& a : task.actions) {
    moved[a.object] = a.object_initial + c.plan.shift;
    j["objects"][a.object] = {moved[a.object].x(), moved[a.object].y(), moved[a.object].z()};
  }
  std::vector<task::SkillLanding> landings;
  const auto w = task::Plan(task, c.plan.start, moved, {}, &landings);
  for (const auto& l : landings)
    j["landings"].push_back({{"object", l.object},
                             {"skill", l.skill},
                             {"gap_at_tau_m", l.gap_at_tau_m},
                             {"gap_m", l.gap_m},
                             {"extra_s", l.extra_s}});
  task::WritePlan(p.plan, w);
  WriteFileAtomic(p.plan / "plan.json", j.dump(2) + "\n");
}

// One shard of the generate stage (no finalize: the run without a shard does that).
PipelineSummary RunGenerateShard(const Stage& generate, const dataset::Shard& shard, int from,
                                 const std::function<void(const dataset::Shard&)>& run) {
  PipelineSummary summary;
  if (from > 0) throw UsageError("pipeline: a shard runs the generate stage only; drop --from");
  if (StageDone(generate)) {
    log::Info("pipeline: generate: unchanged and finalized; shard {}/{} has nothing to do",
              shard.index, shard.count);
    summary.stages.push_back({"generate", "skipped", 0});
    return summary;
  }
  if (const std::string started = StartedKey(generate); !started.empty() && started != generate.key)
    throw Error(fmt::format(
        "pipeline: {}: made with other inputs (its stage.json has another key: a setting or a "
        "mesh file changed); shards cannot start it afresh while others may be writing: "
        "remove the folder, or run the pipeline once without --shard",
        generate.dir.string()));
  const auto t0 = SteadyClock::now();
  run(shard);
  summary.stages.push_back({"generate", "ran", SecondsSince(t0)});
  return summary;
}

}  // namespace

PipelineSummary RunPipeline(const PipelineConfig& c, const PipelineOptions& o) {
  if (o.out.empty()) throw UsageError("pipeline: --out is required");
  const StageRange range = RangeOf(o);
  fs::create_directories(o.out);
  WriteFileAtomic(o.out / "pipeline.resolved.yaml", c.resolved_yaml);
  const RunPaths p = MakeRunPaths(o);

  const dataset::ProjectConfig objects = dataset::LoadProjectConfig(c.objects, c.objects_set);
  const demo::DemoConfig demo_config = demo::LoadDemoConfig(c.demo.config, c.demo.set);
  const fs::path start_weights = train_export::ResolveStartWeights(c.train_weights, c.train.model);
  const StageKeys keys = MakeStageKeys(c, o, p, objects, demo_config.hash, start_weights);
  if (!p.simulated && c.imitate.detections == "truth")
    throw UsageError(
        "pipeline: imitate.detections: truth needs a simulated demonstration, not "
        "--recording");

  const auto generate = [&](const dataset::Shard& shard) {
    dataset::GenerateOptions g = GenerateOptionsOf(c, p, o.progress);
    g.shard = shard;
    if (shard.count > 1) {
      g.finalize = false;
    } else {
      g.restart_if_changed = true;  // one process: the stage starts afresh
    }
    const auto r = dataset::RunGenerate(DatasetConfig(objects, demo_config, c, p.dataset), g);
    if (shard.count > 1)
      log::Info(
          "pipeline: generate shard {}/{}: {} scene(s) made, {} already there; run the "
          "pipeline without a shard once all shards are done to finalize and go on",
          shard.index, shard.count, r.scenes_done, r.scenes_skipped);
  };
  const std::vector<Stage> stages = {
      {"generate", p.dataset, keys.generate, /*resumable=*/true, [&] { generate({}); }},
      {"train", p.train, keys.train, false, [&] { TrainStage(c, p, start_weights); }},
      {"validate", p.validate, keys.validate, false, [&] { ValidateStage(c, p); }},
      {"demo", p.demo, keys.demo, /*resumable=*/true, [&] { DemoStage(c, p, o.progress); }},
      {"imitate", p.imitate, keys.imitate, false, [&] { ImitateStage(c, p); }},
      {"plan", p.plan, keys.plan, false, [&] { PlanStage(c, p); }},
  };

  const dataset::Shard shard = dataset::ResolveShard(o.shard, o.shard_count);
  if (shard.count > 1) return RunGenerateShard(stages[0], shard, range.from, generate);
  PipelineSummary summary;
  for (int i = 0; i < static_cast<int>(stages.size()); ++i)
    summary.stages.push_back(RunOrSkip(stages[static_cast<std::size_t>(i)], i, range));
  // The report: always rewritten when in range (it only reads).
  StageRecord report{"report", "not run", 0};
  if (range.until == static_cast<int>(kStages.size()) - 1) {
    const auto t0 = SteadyClock::now();
    ReportInputs in;
    in.run = o.out;
    in.stages = summary.stages;
    in.recording = p.recording;
    in.simulated = p.simulated;
    const auto files = WriteReport(in);
    summary.report_html = files.html;
    summary.report_md = files.markdown;
    report.seconds = SecondsSince(t0);
    report.status = "ran";
  }
  summary.stages.push_back(report);
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const auto& s : summary.stages)
    j.push_back({{"stage", s.name}, {"status", s.status}, {"seconds", s.seconds}});
  WriteFileAtomic(o.out / "stages.json", j.dump(2) + "\n");
  return summary;
}

}  // namespace cad2skill::pipeline
