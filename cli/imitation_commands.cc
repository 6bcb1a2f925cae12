// Commands of the demonstration and its skills: simulate-demo, imitate, plan, segment, dmp,
// recording.
#include "cli/commands.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "cli/flags.h"
#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "demo/simulate.h"
#include "detect/dataset.h"
#include "dmp/dmp.h"
#include "recording/realsense_bag.h"
#include "recording/recording.h"
#include "segmentation/segment.h"
#include "task/imitate.h"
#include "task/task_model.h"
#include "trajectory/tracks.h"

namespace cad2skill::cli {

Command SimulateDemoCommand() {
  return {
      "simulate-demo",
      "a synthetic RGB-D recording of a hand doing the pick-and-place task, with ground truth",
      [](CLI::App& app) {
        auto flags = std::make_shared<ConfigFlags>();
        auto options = std::make_shared<demo::SimulateOptions>();
        auto size = std::make_shared<std::string>();
        auto frames = std::make_shared<std::string>();
        auto camera = std::make_shared<std::string>();
        auto seed = std::make_shared<std::int64_t>(-1);
        flags->Add(app);
        app.add_option("--out", options->out, "recording folder, e.g. demos/NAME")->required();
        app.add_option("--camera", *camera,
                       "camera preset: front, high, left, right, side (default: config)");
        app.add_option("--size", *size, "colour and depth size WxH (default: config, 1280x720)");
        app.add_option("--seed", *seed, "seed (default: config)");
        app.add_option("--frames", *frames,
                       "render only frames A:B (half-open); truth covers every frame");
        app.add_option("--renderer", options->renderer,
                       "raster (default) or pathtrace (slow; reference frames)")
            ->check(CLI::IsMember({"raster", "pathtrace"}));
        return [=] {
          if (!size->empty()) ParseSize(*size, &options->width, &options->height);
          if (!frames->empty()) {
            char colon = 0;
            std::istringstream in(*frames);
            if (!(in >> options->first_frame >> colon >> options->end_frame) || colon != ':' ||
                options->first_frame < 0 || options->end_frame <= options->first_frame || !in.eof())
              throw UsageError("--frames: expected A:B with 0 <= A < B, got '" + *frames + "'");
          }
          std::vector<std::string> overrides = flags->overrides;
          if (!camera->empty()) overrides.push_back("camera.preset=" + *camera);
          if (*seed >= 0) overrides.push_back("seed=" + std::to_string(*seed));
          const auto config = demo::LoadDemoConfig(flags->file, overrides);
          options->progress = true;
          const auto s = demo::SimulateDemo(config, *options);
          std::printf("%d frames (%.1f s at 30 FPS) in %s: %d rendered, %d already there\n",
                      s.frames, s.duration_s, options->out.c_str(), s.written, s.skipped);
          if (s.written > 0) {
            std::printf("valid depth: hand %.1f%%, objects %.1f%%\n", 100 * s.hand_depth_valid,
                        100 * s.object_depth_valid);
            std::printf("seconds: timeline %.1f, render %.1f, sensor %.1f, write %.1f\n",
                        s.seconds_timeline, s.seconds_render, s.seconds_sensor, s.seconds_write);
          }
        };
      }};
}

Command ImitateCommand() {
  return {"imitate", "one RGB-D recording to a task model: trajectories, segmentation, DMPs",
          [](CLI::App& app) {
            auto o = std::make_shared<task::ImitateOptions>();
            auto config = std::make_shared<std::string>();
            auto overrides = std::make_shared<std::vector<std::string>>();
            auto names = std::make_shared<std::string>();
            auto data = std::make_shared<std::string>();
            auto pieces = std::make_shared<std::string>();
            app.add_option("recording", o->recording,
                           "recording folder (docs/recording-format.md) or RealSense .bag")
                ->required()
                ->check(CLI::ExistingPath);
            auto depth_model = std::make_shared<std::string>();
            auto depth_output = std::make_shared<std::string>();
            app.add_option("--depth-model", *depth_model,
                           "ONNX monocular depth model for detections without valid depth");
            app.add_option("--depth-model-output", *depth_output,
                           "what the depth model returns: depth (default) or inverse_depth")
                ->check(CLI::IsMember({"depth", "inverse_depth"}));
            app.add_option("--objects", o->objects_model, "YOLO-OBB ONNX model of the objects");
            app.add_option("--hand", o->hand,
                           "auto (the RGB-D foreground, no model), none (the objects' own hand "
                           "class) or a YOLO ONNX model with a hand class; default: none when the "
                           "objects have a hand class, else auto");
            app.add_option("--hand-class", o->hand_class, "the hand's class name (default: hand)");
            app.add_option("--detections", o->detections,
                           "instead of models: a folder of YOLO-OBB label files NNNNNN.txt");
            app.add_option("--names", *names, "class names a,b,c of --detections");
            app.add_option("--data", *data, "a data.yaml whose names are those of --detections");
            app.add_option("--pieces", *pieces,
                           "the task's objects a,b (default: every one that moves)");
            auto fixtures = std::make_shared<std::string>();
            app.add_option("--fixtures", *fixtures,
                           "objects that never move a,b (boxes): never task objects");
            app.add_option("--drop-detections", o->drop_detections,
                           "drop this fraction of detections at random (robustness studies)")
                ->check(CLI::Range(0.0, 1.0));
            app.add_option("--seed", o->seed, "seed of --drop-detections");
            app.add_option("--config", *config, "imitation config (imitate: keys)");
            app.add_option("--set", *overrides, "override a config key: key.path=value");
            auto truth = std::make_shared<std::string>();
            app.add_option(
                   "--truth", *truth,
                   "a simulated recording's truth/events.json: score order, grasp and release")
                ->check(CLI::ExistingFile);  // checked before the run, not after it
            app.add_option("--out", o->out, "output folder")->required();
            return [=] {
              if (!names->empty()) o->names = SplitList(*names, ',');
              if (!data->empty()) o->names = detect::ReadDataYaml(*data, "").names;
              if (!pieces->empty()) o->pieces = SplitList(*pieces, ',');
              if (!fixtures->empty()) o->fixtures = SplitList(*fixtures, ',');
              if (!config->empty() || !overrides->empty())
                o->config = task::LoadImitateConfig(*config, *overrides);
              if (!depth_model->empty()) o->config.depth_model.model = *depth_model;
              if (!depth_output->empty()) o->config.depth_model.output = *depth_output;
              const auto r = task::RunImitation(*o);
              std::printf("%zu frames; static: %zu object(s); task: %zu pick-and-place action(s)\n",
                          r.times.size(), r.static_objects.size(), r.task.actions.size());
              for (const auto& s : r.segmentation.sequence)
                std::printf("  %-8s %-14s frames %d-%d\n", s.skill.c_str(), s.object.c_str(),
                            s.start, s.end);
              std::printf("task model: %s\n", (o->out / "task.json").c_str());
              if (!truth->empty()) {
                const auto c = task::WriteTruthEvaluation(r, *truth, o->out);
                std::printf(
                    "truth: order %s; max |grasp error| %d frames, max |release error| %d frames\n",
                    c.order_correct ? "correct" : "WRONG", c.max_grasp_error, c.max_release_error);
                for (const auto& p : c.pieces) {
                  std::printf("  %-14s %s grasp %+d, release %+d; tracked in %d frames",
                              p.name.c_str(), p.found ? "found" : "MISSING", p.grasp_error,
                              p.release_error, p.tracked_frames);
                  if (p.visible_frames >= 0)
                    std::printf(", %d of the %d at least half visible", p.tracked_visible_frames,
                                p.visible_frames);
                  std::printf("\n");
                }
                if (c.hand_frames_compared > 0)
                  std::printf("  hand: median %.1f mm from the truth over %d frames in view\n",
                              1000 * c.hand_median_error_m, c.hand_frames_compared);
              }
            };
          }};
}

Command PlanCommand() {
  return {
      "plan", "adapt a task model to a new start and new object positions: waypoints and URScript",
      [](CLI::App& app) {
        auto file = std::make_shared<std::string>();
        auto start = std::make_shared<std::string>();
        auto objects = std::make_shared<std::string>();
        auto out = std::make_shared<std::string>();
        auto dt = std::make_shared<double>(0.02);
        app.add_option("--task", *file, "task.json from imitate")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option("--start", *start, "end-effector start x,y,z (robot frame, metres)")
            ->required();
        app.add_option("--objects", *objects, "new object positions name=x,y,z;name=x,y,z");
        app.add_option("--dt", *dt, "waypoint spacing of the DMP rollouts, seconds")
            ->check(FiniteRange(1e-4, 10));
        auto reach = std::make_shared<double>(task::PlanOptions{}.max_reach_m);
        auto box_min = std::make_shared<std::string>();
        auto box_max = std::make_shared<std::string>();
        app.add_option("--max-reach", *reach,
                       "every waypoint within this distance of the robot base, metres")
            ->check(CLI::PositiveNumber)
            ->capture_default_str();
        app.add_option("--workspace-min", *box_min, "x,y,z: the workspace box's low corner");
        app.add_option("--workspace-max", *box_max, "x,y,z: the workspace box's high corner");
        app.add_option("--out", *out, "output folder")->required();
        return [=] {
          const auto task = task::TaskModel::FromJson(ReadFile(*file), *file);
          std::map<std::string, Eigen::Vector3d> moved;
          for (const auto& item : SplitList(*objects, ';')) {
            const auto eq = item.find('=');
            if (eq == std::string::npos)
              throw UsageError("--objects: expected name=x,y,z, got '" + item + "'");
            const std::string name = item.substr(0, eq);
            if (moved.count(name)) throw UsageError("--objects: '" + name + "' is given twice");
            moved[name] = ParsePoint(item.substr(eq + 1), "--objects " + name);
          }
          task::PlanOptions po;
          po.dt = *dt;
          po.max_reach_m = *reach;
          if (!box_min->empty()) po.workspace_min = ParsePoint(*box_min, "--workspace-min");
          if (!box_max->empty()) po.workspace_max = ParsePoint(*box_max, "--workspace-max");
          if (!(po.workspace_min.array() < po.workspace_max.array()).all())
            throw UsageError("--workspace-min must lie below --workspace-max on every axis");
          std::vector<task::SkillLanding> landings;
          const auto w = task::Plan(task, ParsePoint(*start, "--start"), moved, po, &landings);
          for (const auto& l : landings)
            log::Info(
                "plan: {} {}: {:.2f} mm from its goal at tau, {:.3f} mm after {:.2f} s more; "
                "lands on it",
                l.object, l.skill, l.gap_at_tau_m * 1e3, l.gap_m * 1e3, l.extra_s);
          task::WritePlan(*out, w);
          std::printf(
              "%zu waypoints over %.1f s for %zu action(s): %s/waypoints.csv, %s/program.script\n",
              w.size(), w.back().time_s, task.actions.size(), out->c_str(), out->c_str());
        };
      }};
}

Command SegmentCommand() {
  return {
      "segment", "trajectories (CSV) to grasp and release frames and the skill sequence",
      [](CLI::App& app) {
        auto hand = std::make_shared<std::string>();
        auto objects = std::make_shared<std::vector<std::string>>();
        auto out = std::make_shared<std::string>();
        auto config = std::make_shared<std::string>();
        auto overrides = std::make_shared<std::vector<std::string>>();
        auto no_smooth = std::make_shared<bool>(false);
        auto fps = std::make_shared<double>(0);
        app.add_option("--hand", *hand, "hand trajectory CSV (time_s, x, y, z)")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option("--object", *objects, "NAME=FILE.csv, once per object")->required();
        app.add_option("--config", *config,
                       "imitation config (imitate: keys): its kalman and segmentation settings");
        app.add_option("--set", *overrides, "override a config key: key.path=value");
        app.add_flag("--no-smooth", *no_smooth,
                     "take the positions as they are: no gap filling, no Kalman/RTS smoothing "
                     "(a row without a position is then an error)");
        app.add_option("--fps", *fps, "frame rate the frame counts scale to (default: from time_s)")
            ->check(CLI::PositiveNumber);
        app.add_option("--out", *out, "write segmentation.json here");
        return [=] {
          task::ImitateConfig cfg;
          if (!config->empty() || !overrides->empty())
            cfg = task::LoadImitateConfig(*config, *overrides);
          const bool smooth = !*no_smooth;
          std::vector<double> times;
          std::set<std::string> seen;
          // As imitate: the positions before smoothing (TrackCsv's raw_ columns when present),
          // gaps carried forward (the hand's backfilled start not valid), then the same
          // Kalman/RTS smoother.
          const auto load = [&](const std::string& name, const std::string& file, bool is_hand) {
            trajectory::CsvReadOptions ro;
            ro.allow_missing = true;
            ro.prefer_raw = smooth;
            auto csv = trajectory::ReadTrajectoryCsv(file, ro);
            if (csv.times.size() < 2)
              throw Error(fmt::format("{}: {} row(s); a trajectory needs at least 2", file,
                                      csv.times.size()));
            if (is_hand) {
              times = csv.times;
            } else {
              if (csv.times.size() != times.size())
                throw Error(fmt::format("{}: {} rows, the hand's {} has {}", file, csv.times.size(),
                                        *hand, times.size()));
              for (std::size_t i = 0; i < times.size(); ++i)
                if (std::abs(csv.times[i] - times[i]) > 1e-6)
                  throw Error(fmt::format("{}:{}: time_s {} but the hand's is {}", file, i + 2,
                                          csv.times[i], times[i]));
            }
            segmentation::Trajectory t{name, csv.position, {}};
            if (!smooth && csv.missing_rows > 0)
              throw Error(fmt::format(
                  "{}:{}: no position ({} row(s) in all); --no-smooth takes the positions as "
                  "they are: without it, missed frames are filled and smoothed",
                  file, csv.first_missing_line, csv.missing_rows));
            if (smooth) {
              std::vector<trajectory::Fill> fill = csv.fill;
              // One-off jumps, as imitate refuses them; a CSV with a fill column (imitate's
              // own) has had that done.
              int refused = 0;
              if (csv.fill.empty())
                for (const int f : trajectory::OneOffJumps(t.position, cfg.tracks.outlier_radius_m,
                                                           cfg.tracks.outlier_half_window_frames,
                                                           cfg.tracks.outlier_reach_frames)) {
                  t.position.row(f).setConstant(std::numeric_limits<double>::quiet_NaN());
                  ++refused;
                }
              if (refused > 0)
                log::Info("segment: {}: {} row(s) refused as one-off jumps (imitate.outliers)",
                          file, refused);
              try {
                trajectory::FillGaps(t.position, fill);
              } catch (const Error&) {
                throw Error(fmt::format("{}: no row has a position", file));
              }
              t.position =
                  trajectory::SmoothConstantVelocity(csv.times, t.position, cfg.tracks.kalman);
              if (is_hand)
                for (const auto f : fill) t.valid.push_back(f != trajectory::Fill::kBackfilled);
            }
            log::Info("segment: {} from {}{}: {} rows, {} without a position{}", name, file,
                      csv.raw ? " (raw_x, raw_y, raw_z)" : "", csv.times.size(), csv.missing_rows,
                      smooth ? ", filled and smoothed" : "");
            return t;
          };
          const auto h = load("hand", *hand, true);
          std::vector<segmentation::Trajectory> objs;
          for (const auto& item : *objects) {
            const auto eq = item.find('=');
            if (eq == std::string::npos || eq == 0)
              throw UsageError("--object: expected NAME=FILE.csv, got '" + item + "'");
            const std::string name = item.substr(0, eq);
            if (!seen.insert(name).second)
              throw UsageError("--object: '" + name + "' is given twice");
            if (!std::filesystem::is_regular_file(item.substr(eq + 1)))
              throw UsageError("--object " + name + ": no file '" + item.substr(eq + 1) + "'");
            objs.push_back(load(name, item.substr(eq + 1), false));
          }
          double rate = *fps;
          if (!(rate > 0)) {  // as a recording's rate: one over the median frame step
            std::vector<double> steps;
            for (std::size_t i = 1; i < times.size(); ++i) steps.push_back(times[i] - times[i - 1]);
            std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2),
                             steps.end());
            rate = 1.0 / steps[steps.size() / 2];
          }
          const auto seg =
              segmentation::Segment(h, objs, segmentation::AtFrameRate(cfg.segment, rate));
          for (const auto& s : seg.sequence)
            std::printf("  %-8s %-14s frames %d-%d\n", s.skill.c_str(), s.object.c_str(), s.start,
                        s.end);
          if (!out->empty()) {
            std::filesystem::create_directories(*out);
            WriteFileAtomic(std::filesystem::path(*out) / "segmentation.json",
                            segmentation::SegmentationJson(seg, {}));
          }
        };
      }};
}

Command DmpCommand() {
  return {"dmp", "fit a DMP to a trajectory CSV, or roll one out to a new start and goal",
          [](CLI::App& app) {
            app.require_subcommand(1);
            auto fit = app.add_subcommand("fit", "learn a DMP from time_s,x,y,z rows");
            auto rollout = app.add_subcommand("rollout", "integrate a DMP from a start to a goal");
            auto csv = std::make_shared<std::string>();
            auto out = std::make_shared<std::string>();
            auto params = std::make_shared<dmp::DmpParams>();
            auto from = std::make_shared<int>(0);
            auto to = std::make_shared<int>(-1);
            fit->add_option("--csv", *csv, "trajectory CSV")->required()->check(CLI::ExistingFile);
            fit->add_option("--from", *from, "first row (default 0)");
            fit->add_option("--to", *to, "last row, inclusive (default: the last)");
            fit->add_option("--basis", params->basis, "basis functions")
                ->check(CLI::Range(2, dmp::kMaxBasis))
                ->capture_default_str();
            fit->add_option("--ridge", params->ridge, "ridge coefficient lambda")
                ->check(FiniteRange(0, 1e12))
                ->capture_default_str();
            auto integrator = std::make_shared<std::string>("movement_primitives");
            fit->add_option("--integrator", *integrator,
                            "rollout integrator: movement_primitives (its RK4, the phase one step "
                            "later) or rk4-textbook")
                ->check(CLI::IsMember({"movement_primitives", "rk4-textbook"}))
                ->capture_default_str();
            fit->add_flag("--allow-final-velocity", params->allow_final_velocity,
                          "keep the demonstration's last velocity (movement_primitives' "
                          "allow_final_velocity)");
            fit->add_option("--out", *out, "DMP JSON")->required();
            auto file = std::make_shared<std::string>();
            auto start = std::make_shared<std::string>();
            auto goal = std::make_shared<std::string>();
            auto dt = std::make_shared<double>(1.0 / 30);
            rollout->add_option("--dmp", *file, "DMP JSON from dmp fit")
                ->required()
                ->check(CLI::ExistingFile);
            rollout->add_option("--start", *start, "x,y,z (default: the demonstration's)");
            rollout->add_option("--goal", *goal, "x,y,z (default: the demonstration's)");
            rollout->add_option("--dt", *dt, "time step, seconds")
                ->check(FiniteRange(1e-6, 10))
                ->capture_default_str();
            auto duration = std::make_shared<double>(-1);
            auto run_time = std::make_shared<double>(-1);
            rollout
                ->add_option("--duration", *duration,
                             "execution time tau in seconds: the movement sped up or slowed "
                             "down (default: the demonstration's)")
                ->check(CLI::PositiveNumber);
            rollout
                ->add_option("--run-time", *run_time,
                             "integrate this long, seconds (default: the duration)")
                ->check(CLI::PositiveNumber);
            rollout->add_option("--out", *out, "rollout CSV")->required();
            return [=] {
              if (fit->parsed()) {
                params->integrator = dmp::ParseIntegrator(*integrator);
                const auto t = trajectory::ReadTrajectoryCsv(*csv);
                const int last = *to < 0 ? static_cast<int>(t.times.size()) - 1 : *to;
                if (*from < 0 || last >= static_cast<int>(t.times.size()) || last - *from < 2)
                  throw UsageError(fmt::format("--from/--to: rows {}..{} of {} (need at least 3)",
                                               *from, last, t.times.size()));
                std::vector<double> times(t.times.begin() + *from, t.times.begin() + last + 1);
                const auto d =
                    dmp::Dmp::Fit(times, t.position.middleRows(*from, last - *from + 1), *params);
                WriteFileAtomic(*out, d.ToJson() + "\n");
                std::printf("DMP over %.2f s (%zu samples, %d basis, lambda %g) -> %s\n", d.tau(),
                            times.size(), params->basis, params->ridge, out->c_str());
              } else {
                const auto d = dmp::Dmp::FromJson(ReadFile(*file), *file);
                const Eigen::VectorXd s =
                    start->empty() ? d.start() : Eigen::VectorXd(ParsePoint(*start, "--start"));
                const Eigen::VectorXd g =
                    goal->empty() ? d.goal() : Eigen::VectorXd(ParsePoint(*goal, "--goal"));
                const Eigen::MatrixXd r = d.Rollout(s, g, *dt, *duration, *run_time);
                std::vector<double> times;  // row i is at i dt (Dmp::TimeGrid)
                for (long i = 0; i < r.rows(); ++i) times.push_back(static_cast<double>(i) * *dt);
                WriteFileAtomic(*out, trajectory::TrajectoryCsv(times, r));
                std::printf("%ld samples over %.4g s (%s) -> %s\n", static_cast<long>(r.rows()),
                            times.back(), dmp::IntegratorName(d.params().integrator).c_str(),
                            out->c_str());
              }
            };
          }};
}

Command RecordingCommand() {
  return {"recording", "inspect a recording (folder, video or RealSense .bag) or convert it",
          [](CLI::App& app) {
            app.require_subcommand(1);
            auto info = app.add_subcommand("info", "frames, rate, size, intrinsics, valid depth");
            auto convert = app.add_subcommand(
                "convert", "to the folder format (--out DIR) or a RealSense bag (--out FILE.bag)");
            auto path = std::make_shared<std::string>();
            auto out = std::make_shared<std::string>();
            auto samples = std::make_shared<int>(10);
            for (auto* sub : {info, convert})
              sub->add_option("recording", *path, "recording folder or .bag")
                  ->required()
                  ->check(CLI::ExistingPath);
            info->add_option("--frames", *samples, "frames read for the valid-depth share")
                ->capture_default_str();
            convert->add_option("--out", *out, "folder, or a .bag file")->required();
            return [=] {
              const auto rec = recording::OpenRecording(*path);
              if (info->parsed()) {
                std::fputs(recording::DescribeRecording(rec, *samples).c_str(), stdout);
                return;
              }
              if (std::filesystem::path(*out).extension() == ".bag")
                recording::WriteRealSenseBag(rec, *out);
              else
                recording::ConvertToFolder(rec, *out);
              std::printf("%zu frames -> %s\n", rec.frames.size(), out->c_str());
            };
          }};
}

}  // namespace cad2skill::cli
