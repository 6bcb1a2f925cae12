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
  if (c.hand_distractors < 0) c.hand_distractors = c.hand ? 0 : 2;
  {
    auto g = p.Map("generate");
    g.Read("scenes", &c.generate.scenes, Range::Closed(1, 1000000));
    g.Read("views", &c.generate.views, Range::Closed(1, 1000));
    g.Read("width", &c.generate.width, Range::Closed(16, 8192));
    g.Read("height", &c.generate.height, Range::Closed(16, 8192));
    g.Read("spp", &c.generate.spp, Range::Closed(0, 1 << 20));
    g.Read("renderer", &c.generate.renderer, {"raster", "pathtrace"});
    g.Finish();
  }
  {
    auto t = p.Map("train");
    t.Read("epochs", &c.train.epochs, Range::Closed(1, 100000));
    t.Read("imgsz", &c.train.imgsz, Range::Closed(32, 4096));
    if (c.train.imgsz % 32 != 0) t.Fail("imgsz", "must be a multiple of 32");
    t.Read("batch", &c.train.batch, Range::Closed(1, 4096));
    t.Read("max_batches", &c.train.max_batches, Range::Closed(0, 1 << 30));
    t.Read("close_mosaic", &c.train.close_mosaic, Range::Closed(0, 100000));
    t.Read("threads", &c.train.threads, Range::Closed(0, 1024));
    t.Read("model", &c.train.model, {"n", "s", "m", "t"});
    t.Read("seed", &c.train.seed);
    t.Read("weights", &c.train.weights);
    if (c.train.weights != "auto" && c.train.weights != "pretrained" && c.train.weights != "none" &&
        !c.train.weights.empty())
      c.train.weights = (fs::absolute(file).parent_path() / c.train.weights).string();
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

// The dataset's project config: the CAD objects (`objects`, as loaded for the stage keys) plus,
// when asked, the proxy hand as a class.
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
    spec.color = demo_config.hand.color;
    spec.instances = Distribution::Constant(c.hand_instances);
    project.scene.objects.push_back(spec);
    project.resolved_yaml += fmt::format(
        "# + pipeline: object 'hand' (the demonstration's proxy hand, {} per scene, "
        "colour {:.3f} {:.3f} {:.3f})\n",
        c.hand_instances, spec.color[0], spec.color[1], spec.color[2]);
    project.hash = HashHex(project.resolved_yaml);
  }
  if (c.hand_distractors > 0) {
    // The hand the demonstration shows, as background: the hand and its sleeved forearm (a
    // shorter piece of it: a whole arm would not fit the views), in the colour ranges the
    // demonstration draws from (demo::DrawHandColors).
    const fs::path hand = dataset_dir / "cad" / "hand_distractor.obj";
    const fs::path sleeve = dataset_dir / "cad" / "sleeve_distractor.obj";
    fs::create_directories(hand.parent_path());
    assets::WriteObj(demo::MakeHandMesh(), hand);
    assets::WriteObj(demo::MakeForearmMesh(0.3, demo_config.hand.forearm_width_m, 0.0), sleeve);
    scene::ObjectSpec h;
    h.name = "hand_distractor";
    h.mesh = hand;
    h.load.unit = assets::Unit::kMetre;
    h.color = {demo::kSkinLight[0], demo::kSkinLight[1], demo::kSkinLight[2]};
    h.color_to = std::array<double, 3>{demo::kSkinDark[0], demo::kSkinDark[1], demo::kSkinDark[2]};
    h.instances = Distribution::Constant(c.hand_distractors);
    h.distractor = true;
    scene::ObjectSpec a = h;
    a.name = "sleeve_distractor";
    a.mesh = sleeve;
    // Any hue: the range's ends are red at the sleeves' highest saturation and value and at
    // their lowest; the hue is drawn per instance.
    const Eigen::Vector3d bright = HsvToRgb(0, demo::kSleeveSaturation[1], demo::kSleeveValue[1]);
    const Eigen::Vector3d dull = HsvToRgb(0, demo::kSleeveSaturation[0], demo::kSleeveValue[0]);
    a.color = {bright[0], bright[1], bright[2]};
    a.color_to = std::array<double, 3>{dull[0], dull[1], dull[2]};
    a.random_hue = true;
    project.scene.objects.push_back(h);
    project.scene.objects.push_back(a);
    project.resolved_yaml += fmt::format(
        "# + pipeline: distractors 'hand_distractor' and 'sleeve_distractor' (the proxy hand and a "
        "0.3 m sleeved forearm, {} of each per scene, no class)\n",
        c.hand_distractors);
    project.hash = HashHex(project.resolved_yaml);
  }
  return project;
}

struct Stage {
  std::string name;
  fs::path dir;
  std::string key;
  std::function<void()> run;
};

bool StageDone(const Stage& s) {
  const auto j = ReadJsonIfPresent(s.dir / "stage.json");
  return j.is_object() && j.value("key", "") == s.key && j.value("finished", false);
}

// The key a stage's stage.json records from its start: "" when it never started.
std::string StartedKey(const Stage& s) {
  const auto j = ReadJsonIfPresent(s.dir / "stage.json");
  return j.is_object() ? j.value("key", "") : "";
}

void WriteStageRecord(const Stage& s, bool finished, double seconds) {
  nlohmann::ordered_json j;
  j["stage"] = s.name;
  j["key"] = s.key;
  j["seconds"] = seconds;
  j["finished"] = finished;
  WriteFileAtomic(s.dir / "stage.json", j.dump(2) + "\n");
}

}  // namespace

std::string StageKey(const std::string& stage, const std::vector<std::string>& settings,
                     const std::vector<fs::path>& files) {
  std::string text = fmt::format("{}|{}", kVersion, stage);
  for (const auto& part : settings) text += fmt::format("|{}", part);
  for (const auto& f : files) {
    if (!fs::is_regular_file(f))
      throw Error(fmt::format("pipeline: {}: input file {} is missing", stage, f.string()));
    text += fmt::format("|{} {}", f.string(), Sha256File(f));
  }
  return HashHex(text);
}

PipelineSummary RunPipeline(const PipelineConfig& c, const PipelineOptions& o) {
  if (o.out.empty()) throw UsageError("pipeline: --out is required");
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
  fs::create_directories(o.out);
  WriteFileAtomic(o.out / "pipeline.resolved.yaml", c.resolved_yaml);

  const fs::path dataset = o.out / "dataset", train = o.out / "train",
                 validate = o.out / "validate", demo_dir = o.out / "demo",
                 imitate = o.out / "imitate", plan = o.out / "plan";
  const fs::path best_onnx = train / "best.onnx";
  const bool simulated = o.recording.empty();
  const fs::path recording = simulated ? demo_dir / "recording" : fs::absolute(o.recording);

  // Keys (StageKey): a stage's resolved settings, its inputs' keys and its input files.
  const dataset::ProjectConfig objects = dataset::LoadProjectConfig(c.objects, c.objects_set);
  std::vector<fs::path> meshes;
  for (const auto& object : objects.scene.objects) meshes.push_back(object.mesh);
  const demo::DemoConfig demo_config = demo::LoadDemoConfig(c.demo.config, c.demo.set);
  const std::string& demo_hash = demo_config.hash;
  const std::string k_generate = StageKey(
      "generate",
      {objects.hash, c.hand ? fmt::format("hand {} {}", c.hand_instances, demo_hash) : "no hand",
       c.hand_distractors > 0 ? fmt::format("hand distractors {} {}", c.hand_distractors, demo_hash)
                              : "no distractors",
       fmt::format("{} {} {} {} {} {}", c.generate.scenes, c.generate.views, c.generate.width,
                   c.generate.height, c.generate.spp, c.generate.renderer)},
      meshes);
  const fs::path start_weights = train_export::ResolveStartWeights(c.train.weights, c.train.model);
  std::vector<fs::path> weights_files;
  if (!start_weights.empty()) weights_files.push_back(start_weights);
  const std::string k_train =
      StageKey("train",
               {k_generate,
                fmt::format("{} {} {} {} {} {} {} {}", c.train.epochs, c.train.imgsz, c.train.batch,
                            c.train.max_batches, c.train.close_mosaic, c.train.threads,
                            c.train.model, c.train.seed),
                start_weights.empty() ? "random weights" : "weights"},
               weights_files);
  const std::string k_validate =
      StageKey("validate", {k_train, fmt::format("{}", c.validate.conf)}, {});
  std::string recording_identity;
  if (!simulated) {
    if (!fs::exists(o.recording))
      throw Error(
          fmt::format("pipeline: --recording {}: no such file or folder", o.recording.string()));
    // The recording's own files (a bag, or a folder's files in sorted order): name, size, time.
    std::vector<fs::path> files;
    if (fs::is_directory(recording)) {
      for (const auto& e : fs::recursive_directory_iterator(recording))
        if (e.is_regular_file()) files.push_back(e.path());
      std::sort(files.begin(), files.end());
    } else {
      files.push_back(recording);
    }
    recording_identity = recording.string();
    for (const auto& f : files)
      recording_identity +=
          fmt::format("|{} {} {}", fs::relative(f, recording.parent_path()).string(),
                      fs::file_size(f), fs::last_write_time(f).time_since_epoch().count());
  }
  // A recording is keyed by its files' names, sizes and times, not their content: it can be
  // gigabytes, read again on every run otherwise.
  const std::string k_demo =
      simulated ? StageKey("demo",
                           {demo_hash, fmt::format("{} {}x{} {}", c.demo.camera, c.demo.width,
                                                   c.demo.height, c.demo.seed)},
                           {})
                : StageKey("recording", {recording_identity}, {});
  const std::string imitate_text = c.imitate.config.empty() ? "" : ReadFile(c.imitate.config);
  std::vector<fs::path> hand_model;
  if (!c.imitate.hand_model.empty()) hand_model.push_back(c.imitate.hand_model);
  const std::string k_imitate =
      StageKey("imitate",
               {c.imitate.detections == "model" ? k_train : "truth", k_demo,
                fmt::format("{} {} {}", c.imitate.detections, c.imitate.confidence,
                            c.imitate.drop_detections),
                imitate_text, Join(c.imitate.fixtures), c.imitate.hand_class, c.imitate.hand},
               hand_model);
  const std::string k_plan =
      StageKey("plan",
               {k_imitate, fmt::format("{} {} {} {} {} {}", c.plan.start.x(), c.plan.start.y(),
                                       c.plan.start.z(), c.plan.shift.x(), c.plan.shift.y(),
                                       c.plan.shift.z())},
               {});

  if (!simulated && c.imitate.detections == "truth")
    throw UsageError(
        "pipeline: imitate.detections: truth needs a simulated demonstration, not "
        "--recording");

  std::vector<Stage> stages;
  const auto generate_options = [&] {
    dataset::GenerateOptions g;
    g.scenes = c.generate.scenes;
    g.views = c.generate.views;
    g.width = c.generate.width;
    g.height = c.generate.height;
    g.spp = c.generate.spp;
    g.renderer = c.generate.renderer;
    g.out = dataset;
    g.progress = o.progress;
    return g;
  };
  stages.push_back({"generate", dataset, k_generate, [&] {
                      dataset::GenerateOptions g = generate_options();
                      g.restart_if_changed = true;  // one process: the stage starts afresh
                      dataset::RunGenerate(DatasetConfig(objects, demo_config, c, dataset), g);
                    }});
  stages.push_back({"train", train, k_train, [&] {
                      train_export::TrainOptions t;
                      t.data_yaml = dataset / "data.yaml";
                      t.out = train;
                      t.epochs = c.train.epochs;
                      t.image_size = c.train.imgsz;
                      t.batch = c.train.batch;
                      t.model = c.train.model;
                      t.seed = c.train.seed;
                      t.threads = c.train.threads;
                      t.max_batches = c.train.max_batches;
                      t.close_mosaic = c.train.close_mosaic;
                      t.weights = start_weights;
                      train_export::Train(t);
                    }});
  stages.push_back({"validate", validate, k_validate, [&] {
                      detect::ValidateRunOptions v;
                      v.model = best_onnx;
                      v.data_yaml = dataset / "data.yaml";
                      v.split = "val";
                      v.out = validate;
                      v.conf = static_cast<float>(c.validate.conf);
                      const auto r = detect::RunValidation(v);
                      WriteFileAtomic(validate / "table.txt", r.table);
                    }});
  stages.push_back({"demo", demo_dir, k_demo, [&] {
                      fs::create_directories(demo_dir);
                      if (!simulated) {
                        WriteFileAtomic(demo_dir / "recording.txt", recording.string() + "\n");
                        return;
                      }
                      std::vector<std::string> set = c.demo.set;
                      set.push_back("camera.preset=" + c.demo.camera);
                      set.push_back("seed=" + std::to_string(c.demo.seed));
                      demo::SimulateOptions so;
                      so.out = recording;
                      so.width = c.demo.width;
                      so.height = c.demo.height;
                      so.progress = o.progress;
                      const auto s =
                          demo::SimulateDemo(demo::LoadDemoConfig(c.demo.config, set), so);
                      nlohmann::ordered_json j;
                      j["frames"] = s.frames;
                      j["duration_s"] = s.duration_s;
                      if (s.written > 0) {
                        j["hand_depth_valid"] = s.hand_depth_valid;
                        j["object_depth_valid"] = s.object_depth_valid;
                      }
                      WriteFileAtomic(demo_dir / "demo_summary.json", j.dump(2) + "\n");
                    }});
  stages.push_back({"imitate", imitate, k_imitate, [&] {
                      task::ImitateOptions io;
                      io.recording = recording;
                      io.out = imitate;
                      if (!c.imitate.config.empty())
                        io.config = task::LoadImitateConfig(c.imitate.config);
                      io.config.confidence = static_cast<float>(c.imitate.confidence);
                      io.drop_detections = c.imitate.drop_detections;
                      io.fixtures = c.imitate.fixtures;
                      io.seed = c.demo.seed;
                      if (c.imitate.detections == "truth") {
                        io.detections = recording / "truth" / "labels";
                        io.names = detect::ReadNamesFromDataYaml(recording / "truth" / "data.yaml");
                      } else {
                        io.objects_model = best_onnx;
                      }
                      io.hand = c.imitate.hand_model.empty() ? c.imitate.hand
                                                             : c.imitate.hand_model.string();
                      io.hand_class = c.imitate.hand_class;
                      const auto r = task::RunImitation(io);
                      const fs::path events = recording / "truth" / "events.json";
                      if (simulated && fs::exists(events))
                        task::WriteTruthEvaluation(r, events, imitate);
                    }});
  stages.push_back(
      {"plan", plan, k_plan, [&] {
         const auto task = task::TaskModel::FromJson(ReadFile(imitate / "task.json"),
                                                     (imitate / "task.json").string());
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
         task::WritePlan(plan, w);
         WriteFileAtomic(plan / "plan.json", j.dump(2) + "\n");
       }});

  PipelineSummary summary;
  const dataset::Shard shard = dataset::ResolveShard(o.shard, o.shard_count);
  if (shard.count > 1) {
    if (from > 0) throw UsageError("pipeline: a shard runs the generate stage only; drop --from");
    if (StageDone(stages[0])) {
      log::Info("pipeline: generate: unchanged and finalized; shard {}/{} has nothing to do",
                shard.index, shard.count);
      summary.stages.push_back({"generate", "skipped", 0});
      return summary;
    }
    if (const std::string started = StartedKey(stages[0]);
        !started.empty() && started != stages[0].key)
      throw Error(fmt::format(
          "pipeline: {}: made with other inputs (its stage.json has another key: a setting or a "
          "mesh file changed); shards cannot start it afresh while others may be writing: "
          "remove the folder, or run the pipeline once without --shard",
          dataset.string()));
    dataset::GenerateOptions g = generate_options();
    g.shard = shard;
    g.finalize = false;
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = dataset::RunGenerate(DatasetConfig(objects, demo_config, c, dataset), g);
    const double seconds = SecondsSince(t0);
    log::Info(
        "pipeline: generate shard {}/{}: {} scene(s) made, {} already there; run the "
        "pipeline without a shard once all shards are done to finalize and go on",
        shard.index, shard.count, r.scenes_done, r.scenes_skipped);
    summary.stages.push_back({"generate", "ran", seconds});
    return summary;
  }
  for (int i = 0; i < static_cast<int>(stages.size()); ++i) {
    const Stage& s = stages[static_cast<std::size_t>(i)];
    StageRecord rec{s.name, "not run", 0};
    const auto previous = ReadJsonIfPresent(s.dir / "stage.json");
    if (previous.is_object()) rec.seconds = previous.value("seconds", 0.0);
    if (i < from || i > until) {
      if (i < from && !StageDone(s))
        throw Error(fmt::format(
            "pipeline: --from {}: stage '{}' has not run with this config ({}); run it first",
            o.from, s.name, (s.dir / "stage.json").string()));
      if (i < from) rec.status = "skipped";  // done and unchanged
      summary.stages.push_back(rec);
      continue;
    }
    // --from STAGE re-runs that stage and the later ones even when unchanged (the settings are
    // in the stage key, the code is not); without it, a stage done with these settings is kept.
    const bool forced = !o.from.empty() && i >= from;
    if (StageDone(s) && !forced) {
      rec.status = "skipped";
      log::Info("pipeline: {}: unchanged, skipped", s.name);
      summary.stages.push_back(rec);
      continue;
    }
    log::Info("pipeline: {} ...", s.name);
    fs::create_directories(s.dir);
    // Stages that cannot resume start from an empty folder, so nothing of an earlier run with
    // other settings (an evaluation against a simulation, plots of other objects) is left.
    // generate and demo resume finished scenes and frames, but only of a run with the same key
    // (stage.json is written with the key when a stage starts): a folder of a run with other
    // inputs, a changed mesh file for one, starts afresh.
    const bool resumable = s.name == "generate" || s.name == "demo";
    const std::string started = StartedKey(s);
    if (!resumable || (!started.empty() && started != s.key)) {
      if (resumable) log::Info("pipeline: {}: the inputs changed: made afresh", s.name);
      fs::remove_all(s.dir);
    }
    fs::create_directories(s.dir);
    WriteStageRecord(s, false, 0);
    const auto t0 = std::chrono::steady_clock::now();
    s.run();
    rec.seconds = SecondsSince(t0);
    rec.status = "ran";
    WriteStageRecord(s, true, rec.seconds);
    log::Info("pipeline: {} done in {:.1f} s", s.name, rec.seconds);
    summary.stages.push_back(rec);
  }
  // The report: always rewritten when in range (it only reads).
  StageRecord report{"report", "not run", 0};
  if (until == static_cast<int>(kStages.size()) - 1) {
    const auto t0 = std::chrono::steady_clock::now();
    ReportInputs in;
    in.run = o.out;
    in.stages = summary.stages;
    in.recording = recording;
    in.simulated = simulated;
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
