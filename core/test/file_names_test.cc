#include "core/file_names.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"

namespace cad2skill {
namespace {

TEST(FileNames, EveryNameIsOnePlainComponent) {
  EXPECT_EQ(FileNameFor("star"), "star");
  EXPECT_EQ(FileNameFor("blue_box-2.0"), "blue_box-2.0");
  EXPECT_EQ(FileNameFor("../../../x"), "_.._.._.._x");
  EXPECT_EQ(FileNameFor("a/b\\c"), "a_b_c");
  EXPECT_EQ(FileNameFor(".."), "_..");
  EXPECT_EQ(FileNameFor(".hidden"), "_.hidden");
  EXPECT_EQ(FileNameFor(""), "_");
  EXPECT_EQ(FileNameFor("M3 screw"), "M3_screw");
  EXPECT_EQ(FileNameFor("new\nline"), "new_line");
  EXPECT_EQ(FileNameFor("caf\xc3\xa9"), "caf__");
  EXPECT_EQ(FileNameFor(std::string(500, 'a')).size(), 100u);
  for (const std::string n : {"../x", "/etc/passwd", "a/../../b", "..", ".", "\x01", "C:\\x"}) {
    const std::string f = FileNameFor(n);
    EXPECT_EQ(f.find('/'), std::string::npos) << n;
    EXPECT_EQ(f.find('\\'), std::string::npos) << n;
    EXPECT_NE(f.front(), '.') << n;
  }
}

TEST(FileNames, TwoNamesNeverShareAFile) {
  EXPECT_NO_THROW(CheckFileNames({"star", "cuboid", "star"}, "class names"));
  EXPECT_THAT(
      [] {
        CheckFileNames({"a/b", "star", "a_b"}, "class names");
      },
      ::testing::ThrowsMessage<Error>(
          ::testing::HasSubstr("class names: 'a/b' and 'a_b' would share the file name 'a_b'")));
}

}  // namespace
}  // namespace cad2skill
