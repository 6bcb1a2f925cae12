#include "core/io.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/parse.h"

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

TEST(Parse, WholeStringsOnlyWithinRange) {
  EXPECT_EQ(ParseInteger("42", "f", 0, 100), 42);
  EXPECT_EQ(ParseInteger("+7", "f", 0, 100), 7);
  EXPECT_EQ(ParseInteger("-3", "f", -5, 5), -3);
  for (const char* bad : {"", "12abc", "1.5", "99999999999999999999", "101", " 4", "0x10"}) {
    try {
      ParseInteger(bad, "x.csv:3: frame", 0, 100);
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()),
                std::string("x.csv:3: frame: '") + bad + "' is not a whole number in [0, 100]");
    }
  }
  EXPECT_DOUBLE_EQ(ParseNumber("2.5e-3", "f"), 2.5e-3);
  for (const char* bad : {"", "1,5", "nan", "inf", "1e999", "3 m"}) {
    try {
      ParseNumber(bad, "x.csv:4: x");
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), std::string("x.csv:4: x: '") + bad + "' is not a number");
    }
  }
}

}  // namespace cad2skill
