#include "core/io.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace cad2skill {
namespace {

TEST(Io, AtomicWriteLeavesNoTemporaryAndReplaces) {
  const auto dir = std::filesystem::temp_directory_path() / "cad2skill_io_test";
  std::filesystem::remove_all(dir);
  WriteFileAtomic(dir / "sub" / "a.txt", "first");
  WriteFileAtomic(dir / "sub" / "a.txt", "second");
  EXPECT_EQ(ReadFile(dir / "sub" / "a.txt"), "second");
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir / "sub")) ++files;
  EXPECT_EQ(files, 1);
  std::filesystem::remove_all(dir);
}

TEST(Io, ErrorsNameThePath) {
  try {
    ReadFile("/nonexistent/x.bin");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/x.bin: cannot open (no such file)");
  }
  EXPECT_THROW(WriteFileAtomic("/proc/cad2skill/x", "y"), Error);
  EXPECT_EQ(HashHex(""), "cbf29ce484222325");
}

}  // namespace
}  // namespace cad2skill
