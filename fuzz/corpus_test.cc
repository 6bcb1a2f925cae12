// Every committed fuzz input (fuzz/corpus/TARGET/*), through its target in the ordinary build:
// inputs that once crashed stay fixed, with or without clang.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "fuzz/targets.h"

namespace cad2skill::fuzz {
namespace {

TEST(FuzzCorpus, EveryCommittedInputIsRefusedOrReadWithoutACrash) {
  const std::filesystem::path root = std::filesystem::path(CAD2SKILL_SOURCE_DIR) / "fuzz/corpus";
  for (const auto& t : Targets()) {
    int inputs = 0;
    for (const auto& e : std::filesystem::directory_iterator(root / t.name)) {
      std::ifstream in(e.path(), std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), {});
      SCOPED_TRACE(e.path().string());
      t.run(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      ++inputs;
    }
    EXPECT_GE(inputs, 3) << "corpus of " << t.name;
  }
}

}  // namespace
}  // namespace cad2skill::fuzz
