// Names users give, written as YAML and read back by yaml-cpp (what Ultralytics' PyYAML and our
// own readers see): the same strings, whatever they hold.
#include "core/yaml_text.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

namespace cad2skill {
namespace {

TEST(YamlText, NamesReadBackAsTheSameStrings) {
  const std::vector<std::string> names = {
      "hand",      "star",   "blue_box-2.0", "a: b",        "- x",         "#1",
      "yes",       "No",     "null",         "~",           "1e3",         "0x1F",
      "",          " lead",  "trail ",       "quote\"d",    "back\\slash", "new\nline",
      "tab\there", "[list]", "{map}",        "&anchor",     "*alias",      "!tag",
      "%dir",      "@at",    "`tick",        "caf\xc3\xa9", "'single'",    "key:",
      "?q",        "|block", ">fold",        "inf",         ".nan"};
  const std::string yaml = YamlNamesMap(names);
  const YAML::Node root = YAML::Load(yaml);
  ASSERT_TRUE(root["names"].IsMap()) << yaml;
  ASSERT_EQ(root["names"].size(), names.size()) << yaml;
  for (std::size_t c = 0; c < names.size(); ++c) {
    const YAML::Node v = root["names"][c];
    ASSERT_TRUE(v.IsScalar()) << names[c];
    EXPECT_EQ(v.as<std::string>(), names[c]) << yaml;
    // A quoted scalar is never read as a bool, a null or a number (its tag is "!").
    if (YamlScalar(names[c]) != names[c]) EXPECT_EQ(v.Tag(), "!") << names[c];
  }
  // Plain words stay plain, as Ultralytics writes them.
  EXPECT_EQ(YamlScalar("parallelogram"), "parallelogram");
  EXPECT_EQ(YamlScalar("obj_000001"), "obj_000001");
  EXPECT_EQ(YamlScalar("yes"), "\"yes\"");
  EXPECT_EQ(YamlScalar("a: b"), "\"a: b\"");
  EXPECT_EQ(yaml.substr(0, 21), "names:\n  0: hand\n  1:");
}

}  // namespace
}  // namespace cad2skill
