// The module graph is layered: a module may include only modules on lower layers (and its own
// headers). This test reads every `#include "module/..."` in the tree and fails on an edge that
// goes up or sideways.
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include <gtest/gtest.h>

namespace {

// Keep in step with docs/architecture.md.
const std::map<std::string, int> kLayers = {
    {"core", 0},         {"assets", 1},   {"recording", 1},    {"scene", 2},   {"physics_drop", 3},
    {"render", 3},       {"annotate", 3}, {"detect", 3},       {"demo", 4},    {"trajectory", 4},
    {"segmentation", 5}, {"dmp", 5},      {"train_export", 4}, {"dataset", 5}, {"task", 6},
    {"pipeline", 7},     {"cli", 8},
};

TEST(Layering, IncludesGoOnlyDownward) {
  const std::filesystem::path root = CAD2SKILL_SOURCE_DIR;
  const std::regex include_re(R"re(^\s*#\s*include\s*"([a-z_]+)/)re");
  int checked = 0;
  for (const auto& [module, layer] : kLayers) {
    const auto dir = root / module;
    if (!std::filesystem::exists(dir)) continue;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
      const auto ext = entry.path().extension();
      if (ext != ".h" && ext != ".cc") continue;
      // Tests of a module may use anything at or below the module's layer.
      const bool is_test = entry.path().string().find("/test/") != std::string::npos;
      std::ifstream in(entry.path());
      std::string line;
      int line_no = 0;
      while (std::getline(in, line)) {
        ++line_no;
        std::smatch m;
        if (!std::regex_search(line, m, include_re)) continue;
        const std::string target = m[1];
        auto it = kLayers.find(target);
        if (it == kLayers.end()) continue;  // not a module (e.g. a third-party folder)
        ++checked;
        if (target == module) continue;
        const bool ok = it->second < layer || (is_test && it->second <= layer);
        EXPECT_TRUE(ok) << entry.path().lexically_relative(root).string() << ":" << line_no << ": "
                        << module << " (layer " << layer << ") includes " << target << " (layer "
                        << it->second << ")";
      }
    }
  }
  EXPECT_GT(checked, 20);
}

}  // namespace
