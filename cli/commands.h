// The table of subcommands. Each registers its flags on a CLI11 subcommand and returns the
// action to run once parsing succeeded. No stage logic lives here.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace cad2skill::cli {

struct Command {
  const char* name;
  const char* help;
  std::function<std::function<void()>(CLI::App&)> setup;
};

Command ValidateConfigCommand();
Command MeshInfoCommand();
Command DropCommand();
Command RenderCommand();
Command GenerateCommand();
Command FinalizeCommand();
Command ExportCommand();
Command TrainCommand();
Command DetectCommand();
Command ValCommand();
Command SimulateDemoCommand();
Command ImitateCommand();
Command PlanCommand();
Command SegmentCommand();
Command DmpCommand();
Command RecordingCommand();
Command PipelineCommand();
Command VersionCommand();

// Adds `--config FILE` and repeated `--set key.path=value` to a subcommand.
struct ConfigFlags {
  std::string file;
  std::vector<std::string> overrides;
  void Add(CLI::App& app, bool required = true);
};

}  // namespace cad2skill::cli
