// Test helper: a fresh, empty folder for the running test, TMPDIR/PREFIX_PID_TEST (the process id
// keeps concurrent runs of the same test apart).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace cad2skill::testing {

// Removes what an earlier run left there; creates the folder unless `create` is false (for
// tests of code that must create it).
inline std::filesystem::path FreshTestDir(const std::string& prefix, bool create = true) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      (prefix + "_" + std::to_string(::getpid()) + "_" + (info ? info->name() : "no_test"));
  std::filesystem::remove_all(dir);
  if (create) std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace cad2skill::testing
