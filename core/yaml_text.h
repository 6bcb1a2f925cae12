// Text for the YAML files cad2skill writes (data.yaml and the like): names that users give
// (objects, classes) go through YamlScalar, so that "a: b", "- x", "#1", "yes", "1e3", "" or a
// name with a quote or a newline reads back as the same string, not as a map, a list, a
// comment, a bool or a number. Plain words stay plain (Ultralytics' own data.yaml style).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace cad2skill {

// `text` as a YAML scalar: plain when it is a word of letters, digits, '_', '-' and '.' that
// starts with a letter or '_' and is not one of YAML 1.1's bool or null words; double-quoted and
// escaped otherwise.
std::string YamlScalar(std::string_view text);

// "names:\n  0: NAME\n  1: NAME\n..." (Ultralytics' map form), each name through YamlScalar.
std::string YamlNamesMap(const std::vector<std::string>& names);

}  // namespace cad2skill
