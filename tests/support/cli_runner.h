// Test helper: runs the `cad2skill` binary as a user would, capturing exit code and output.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/io.h"

namespace cad2skill::testing {

struct CliResult {
  int code = -1;
  std::string out, err;
};

// Runs `cad2skill ARGS` with no standard input; stdout and stderr go through files in `dir`.
inline CliResult RunCli(const std::filesystem::path& dir, const std::string& args) {
  const auto out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string cmd = std::string(CAD2SKILL_BINARY) + " " + args + " >" + out.string() + " 2>" +
                          err.string() + " </dev/null";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFile(out);
  r.err = ReadFile(err);
  return r;
}

}  // namespace cad2skill::testing
