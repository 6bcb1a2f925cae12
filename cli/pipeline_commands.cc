// The end-to-end command and the version: pipeline, version.
#include "cli/commands.h"

#include <cstdio>

#include "cli/flags.h"
#include "core/version.h"
#include "pipeline/pipeline.h"

namespace cad2skill::cli {

Command PipelineCommand() {
  return {"pipeline",
          "CAD files to a robot program in one run: generate, train, validate, demo, imitate, "
          "plan, report",
          [](CLI::App& app) {
            auto flags = std::make_shared<ConfigFlags>();
            flags->Add(app);
            auto o = std::make_shared<pipeline::PipelineOptions>();
            app.add_option("--out", o->out, "run folder (runs/NAME)")->required();
            app.add_option("--recording", o->recording,
                           "the user's recording (folder or RealSense .bag); default: simulate one")
                ->check(CLI::ExistingPath);
            app.add_option("--from", o->from, "first stage to run (earlier ones must be done)")
                ->check(CLI::IsMember(pipeline::kStages));
            app.add_option("--until", o->until, "last stage to run")
                ->check(CLI::IsMember(pipeline::kStages));
            app.add_option(
                "--shard", o->shard,
                "I/N: make only this shard's scenes of the generate stage (default: "
                "from SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX, AWS_BATCH_JOB_ARRAY_INDEX)");
            app.add_option("--shard-count", o->shard_count,
                           "N for JOB_COMPLETION_INDEX (Kubernetes Indexed Jobs)");
            return [=] {
              const auto config = pipeline::LoadPipelineConfig(flags->file, flags->overrides);
              o->progress = true;
              const auto s = pipeline::RunPipeline(config, *o);
              for (const auto& st : s.stages)
                std::printf("%-9s %-8s %8.1f s\n", st.name.c_str(), st.status.c_str(), st.seconds);
              if (!s.report_html.empty())
                std::printf("report: %s (summary: %s)\n", s.report_html.c_str(),
                            s.report_md.c_str());
            };
          }};
}

Command VersionCommand() {
  return {"version", "print the version",
          [](CLI::App&) { return [] { std::printf("cad2skill %s\n", kVersion); }; }};
}

}  // namespace cad2skill::cli
