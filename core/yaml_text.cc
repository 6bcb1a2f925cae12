#include "core/yaml_text.h"

#include <algorithm>
#include <array>
#include <cctype>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace cad2skill {

std::string YamlScalar(std::string_view text) {
  const auto word_char = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  };
  bool plain = !text.empty() &&
               (std::isalpha(static_cast<unsigned char>(text.front())) || text.front() == '_') &&
               std::all_of(text.begin(), text.end(), word_char);
  if (plain) {
    std::string lower(text);
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    static constexpr std::array<std::string_view, 11> kReserved = {
        "y", "n", "yes", "no", "on", "off", "true", "false", "null", "nan", "inf"};
    plain = std::find(kReserved.begin(), kReserved.end(), lower) == kReserved.end();
  }
  if (plain) return std::string(text);
  YAML::Emitter out;
  out << YAML::DoubleQuoted << std::string(text);
  return out.c_str();
}

std::string YamlNamesMap(const std::vector<std::string>& names) {
  std::string yaml = "names:\n";
  for (std::size_t c = 0; c < names.size(); ++c)
    yaml += fmt::format("  {}: {}\n", c, YamlScalar(names[c]));
  return yaml;
}

}  // namespace cad2skill
