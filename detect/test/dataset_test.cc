// data.yaml reading: yaml-cpp's bare "bad conversion" becomes an error naming the file, the line
// and what was expected (found by the data_yaml fuzz target).
#include "detect/dataset.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"

namespace cad2skill::detect {
namespace {

using ::testing::HasSubstr;

TEST(DataYaml, AValueOfTheWrongTypeNamesTheFileAndLine) {
  const auto file = std::filesystem::temp_directory_path() /
                    ("cad2skill_data_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << "names:\n  0: a\n  one: b\n";
  try {
    ReadDataYaml(file, "");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(file.string() + ":3:3: bad conversion (a value of the wrong "
                                                    "type: names are a list or 'ID: name'"));
  }
  std::ofstream(file) << "names: [a, b]\n";
  EXPECT_EQ(ReadDataYaml(file, "").names, (std::vector<std::string>{"a", "b"}));
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace cad2skill::detect
