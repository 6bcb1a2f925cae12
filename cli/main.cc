// cad2skill: CAD files and one demonstration to robot skills. One binary, many subcommands.
#include <algorithm>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "cli/commands.h"
#include "core/config.h"
#include "core/error.h"
#include "core/log.h"
#include "core/memory.h"
#include "core/temp_files.h"
#include "core/version.h"

int main(int argc, char** argv) {
  using namespace cad2skill;
  // Freed memory stays in the process: the tensor stages re-allocate the same large buffers
  // every batch or frame (core/memory.h; training 18 -> 34 images/s, a 320 detection 43 -> 35 ms).
  KeepFreedMemory();
  // SIGINT and SIGTERM: the temporaries being written removed, a message, exit 130 / 143.
  InstallStopHandlers();
  CLI::App app{
      "cad2skill: synthetic data from CAD, a detector, and robot skills from one "
      "demonstration"};
  app.require_subcommand(1);
  app.set_version_flag("--version", kVersion);
  std::string level = "info";
  app.add_option("--log-level", level, "debug, info, warn, error or off")->capture_default_str();

  const std::vector<cli::Command> commands = {
      cli::ValidateConfigCommand(),
      cli::MeshInfoCommand(),
      cli::DropCommand(),
      cli::RenderCommand(),
      cli::GenerateCommand(),
      cli::FinalizeCommand(),
      cli::TrainCommand(),
      cli::ExportCommand(),
      cli::DetectCommand(),
      cli::ValCommand(),
      cli::SimulateDemoCommand(),
      cli::ImitateCommand(),
      cli::PlanCommand(),
      cli::SegmentCommand(),
      cli::DmpCommand(),
      cli::RecordingCommand(),
      cli::PipelineCommand(),
      cli::VersionCommand(),
  };
  std::function<void()> action;
  std::vector<std::pair<CLI::App*, std::function<void()>>> actions;
  for (const auto& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    actions.emplace_back(sub, c.setup(*sub));
  }
  // A first word that is no command: say so (CLI11 would answer "A subcommand is required").
  if (argc > 1 && argv[1][0] != '-') {
    std::vector<std::string> known;
    for (const auto& c : commands) known.push_back(c.name);
    if (std::find(known.begin(), known.end(), argv[1]) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      std::fprintf(stderr, "cad2skill: unknown command '%s' (commands: %s)\n", argv[1],
                   list.c_str());
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    log::SetLevel(log::ParseLevel(level));
    for (auto& [sub, run] : actions) {
      if (sub->parsed()) run();
    }
  } catch (const UsageError& e) {
    std::fprintf(stderr, "cad2skill: %s\n", e.what());
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "cad2skill: invalid config (%zu problem%s):\n%s\n", e.issues().size(),
                 e.issues().size() == 1 ? "" : "s", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cad2skill: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
