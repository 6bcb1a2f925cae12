#include "core/file_names.h"

#include <cctype>
#include <map>

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill {

std::string FileNameFor(std::string_view name) {
  std::string out;
  for (const char ch : name.substr(0, 100)) {
    const auto c = static_cast<unsigned char>(ch);
    const bool ok = c < 128 && (std::isalnum(c) || c == '_' || c == '-' || c == '.');
    out += ok ? ch : '_';
  }
  if (out.empty() || out.front() == '.') out.insert(out.begin(), '_');
  return out;
}

void CheckFileNames(const std::vector<std::string>& names, std::string_view what) {
  std::map<std::string, const std::string*> seen;
  for (const auto& n : names) {
    const auto [it, fresh] = seen.emplace(FileNameFor(n), &n);
    if (!fresh && *it->second != n)
      throw Error(fmt::format("{}: '{}' and '{}' would share the file name '{}'; rename one", what,
                              *it->second, n, it->first));
  }
}

}  // namespace cad2skill
