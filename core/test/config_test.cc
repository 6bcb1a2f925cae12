#include "core/config.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

struct Sample {
  double rate = 480;
  int iterations = 20;
  std::string mode = "auto";
  Distribution strength = Distribution::Constant(1);
  std::vector<double> color = {0.5, 0.5, 0.5};
  bool flag = false;
};

Sample Load(ConfigDocument& doc) {
  Sample s;
  auto root = doc.Root();
  auto sim = root.Map("sim");
  sim.Read("rate_hz", &s.rate, Range::Positive());
  sim.Read("iterations", &s.iterations, Range::Closed(1, 100));
  sim.Read("mode", &s.mode, {"auto", "hull"});
  sim.Read("flag", &s.flag);
  sim.Finish();
  auto light = root.Map("light");
  light.Read("strength", &s.strength, Range::Closed(0, 10));
  light.Read("color", &s.color, 3, Range::Closed(0, 1));
  light.Finish();
  root.Finish();
  return s;
}

std::vector<std::string> Issues(const std::string& yaml, std::vector<std::string> overrides = {}) {
  try {
    auto doc = ConfigDocument::LoadString(yaml, "test.yaml", overrides);
    Load(doc);
    doc.ThrowIfErrors();
  } catch (const ConfigError& e) {
    return e.issues();
  }
  return {};
}

TEST(Config, MissingKeysKeepDefaults) {
  auto doc = ConfigDocument::LoadString("sim: {iterations: 7}\n", "test.yaml");
  const Sample s = Load(doc);
  doc.ThrowIfErrors();
  EXPECT_EQ(s.rate, 480);
  EXPECT_EQ(s.iterations, 7);
  EXPECT_EQ(s.mode, "auto");
  EXPECT_EQ(s.strength.kind(), Distribution::Kind::kConstant);
}

TEST(Config, ErrorsNameFileLineColumnKeyAndValidChoices) {
  const std::string yaml =
      "sim:\n"
      "  rate_hz: fast\n"
      "  iterations: 0\n"
      "  mode: convex\n"
      "  rate: 3\n"
      "light:\n"
      "  strength: {uniform: [3, 60]}\n";
  EXPECT_THAT(Issues(yaml),
              ElementsAre("test.yaml:2:12: sim.rate_hz: expected a number, got 'fast'",
                          "test.yaml:3:15: sim.iterations: 0 is out of range [1, 100]",
                          "test.yaml:4:9: sim.mode: 'convex' is not one of: auto, hull",
                          "test.yaml:5:3: sim.rate: unknown key (valid keys: flag, iterations, "
                          "mode, rate_hz)",
                          "test.yaml:7:13: light.strength: {uniform: [3, 60]} reaches outside "
                          "the valid range [0, 10]"));
}

TEST(Config, UnknownTopLevelKeyAndWrongTypes) {
  EXPECT_THAT(Issues("sim: 5\nlights: {}\n"),
              ElementsAre("test.yaml:1:6: sim: expected a mapping, got '5'",
                          "test.yaml:2:1: lights: unknown key (valid keys: light, sim)"));
  EXPECT_THAT(Issues("sim: {iterations: 2.5, flag: maybe}\n"),
              ElementsAre("test.yaml:1:19: sim.iterations: expected an integer, got '2.5'",
                          "test.yaml:1:30: sim.flag: expected true or false, got 'maybe'"));
  EXPECT_THAT(Issues("light: {color: [1, 2]}\n"),
              ElementsAre("test.yaml:1:16: light.color: expected a list of 3 numbers, got a list"));
}

TEST(Config, Distributions) {
  auto doc = ConfigDocument::LoadString("light: {strength: {normal: [5, 20]}}\n", "test.yaml");
  const Sample s = Load(doc);
  doc.ThrowIfErrors();
  ASSERT_EQ(s.strength.kind(), Distribution::Kind::kNormal);
  Rng rng(1);
  for (int i = 0; i < 1000; ++i) {
    const double v = s.strength.Sample(rng);
    EXPECT_GE(v, 0);  // clamped to the key's range
    EXPECT_LE(v, 10);
  }
  EXPECT_THAT(Issues("light: {strength: {gamma: [1, 2]}}\n"),
              ElementsAre("test.yaml:1:19: light.strength: unknown distribution 'gamma' (valid: "
                          "uniform, normal, choice, integers)"));
  EXPECT_THAT(Issues("light: {strength: {uniform: [5, 3]}}\n"),
              ElementsAre("test.yaml:1:19: light.strength: uniform: expected [lo, hi] with lo <= "
                          "hi, got a list"));
  EXPECT_THAT(Issues("light: {strength: {choice: [1, 2, 3]}}\n"), ElementsAre());
  EXPECT_THAT(Issues("light: {strength: {integers: [1, 4]}}\n"), ElementsAre());
}

TEST(Config, OverridesGoThroughTheSameChecks) {
  auto doc = ConfigDocument::LoadString("sim: {iterations: 7}\n", "test.yaml",
                                        {"sim.iterations=9", "light.strength={uniform: [1, 2]}"});
  const Sample s = Load(doc);
  doc.ThrowIfErrors();
  EXPECT_EQ(s.iterations, 9);
  EXPECT_EQ(s.strength.kind(), Distribution::Kind::kUniform);
  EXPECT_THAT(Issues("sim: {iterations: 7}\n", {"sim.iterations=500"}),
              ElementsAre("--set sim.iterations=500: sim.iterations: 500 is out of range [1, "
                          "100]"));
  EXPECT_THAT(Issues("", {"sim.typo=1"}),
              ElementsAre("--set sim.typo=1: sim.typo: unknown key (valid keys: flag, "
                          "iterations, mode, rate_hz)"));
  EXPECT_THROW(ConfigDocument::LoadString("", "t", {"novalue"}), ConfigError);
}

TEST(Config, SyntaxErrorNamesLine) {
  try {
    ConfigDocument::LoadString("sim:\n  rate_hz: [1, 2\n", "bad.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.yaml:3:1: YAML syntax error"));
  }
  try {
    ConfigDocument::LoadFile("/nonexistent/c.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/c.yaml: cannot open config file (no such file)");
  }
}

TEST(Config, ResolvedYamlHoldsDefaultsAndReloads) {
  auto doc = ConfigDocument::LoadString("sim: {iterations: 7}\n", "test.yaml");
  Load(doc);
  const std::string resolved = doc.ResolvedYaml();
  EXPECT_THAT(resolved, HasSubstr("rate_hz: 480"));
  EXPECT_THAT(resolved, HasSubstr("iterations: 7"));
  auto again = ConfigDocument::LoadString(resolved, "resolved.yaml");
  const Sample s = Load(again);
  again.ThrowIfErrors();
  EXPECT_EQ(s.iterations, 7);
  EXPECT_EQ(again.ResolvedYaml(), resolved);
}

}  // namespace
}  // namespace cad2skill

namespace cad2skill {
namespace {

TEST(Config, DuplicateKeysAndKeysWithoutAValueAreErrors) {
  // The second value of a key given twice would never be checked: both are named.
  EXPECT_THAT(Issues("sim:\n  rate_hz: 100\n  rate_hz: abc\n"),
              ElementsAre("test.yaml:3:3: sim.rate_hz: given twice (first at line 2)"));
  EXPECT_THAT(Issues("sim:\n  rate_hz: 1\nlight: {}\nsim:\n  mode: hull\n"),
              ElementsAre(HasSubstr("test.yaml:4:1: sim: given twice (first at line 1)")));
  // A key with no value is not the default.
  EXPECT_THAT(Issues("sim:\n  rate_hz:\n"),
              ElementsAre(HasSubstr("test.yaml:2:3: sim.rate_hz: no value")));
  EXPECT_THAT(Issues("sim:\n  mode: ~\n"), ElementsAre(HasSubstr("sim.mode: no value")));
  EXPECT_THAT(Issues("sim: {}\n", {"sim.iterations="}),
              ElementsAre(HasSubstr("--set sim.iterations=: sim.iterations: no value")));
  // A key that only an override made is blamed on the override, not on the file.
  EXPECT_THAT(Issues("sim: {}\n", {"nonexist.key=1"}),
              ElementsAre(HasSubstr("--set nonexist.key=1: nonexist: unknown key")));
  // A folder given as the config file.
  EXPECT_THAT([] { ConfigDocument::LoadFile(std::filesystem::temp_directory_path()); },
              ::testing::ThrowsMessage<Error>(HasSubstr("is a folder, not a config file")));
  // An empty mapping stays an empty mapping (its defaults).
  EXPECT_THAT(Issues("sim:\nlight: {}\n"), ElementsAre());
}

// A 50 MB config of one long list took 6 GB and did not finish in 120 s (issue 21).
TEST(Config, FilesLargerThanTheLimitAreRefusedBeforeParsing) {
  std::string text = "x: [";
  while (text.size() <= kMaxYamlBytes) text += "1,";
  text += "1]\n";
  try {
    ConfigDocument::LoadString(text, "big.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("big.yaml: " + std::to_string(text.size()) +
                                    " bytes; a config is at most 1048576 bytes"));
  }
  const auto file = std::filesystem::temp_directory_path() / "cad2skill_big_config.yaml";
  WriteFileAtomic(file, text);
  EXPECT_THROW(ConfigDocument::LoadFile(file), Error);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace cad2skill
