#include "core/parse.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill {

long long ParseInteger(std::string_view text, std::string_view where, long long lo, long long hi) {
  std::string_view t = text;
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  long long v = 0;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size() || v < lo || v > hi) {
    throw Error(fmt::format("{}: '{}' is not a whole number in [{}, {}]", where, text, lo, hi));
  }
  return v;
}

double ParseNumber(std::string_view text, std::string_view where) {
  const std::string s(text);
  char* end = nullptr;
  const double v = s.empty() ? 0.0 : std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v)) {
    throw Error(fmt::format("{}: '{}' is not a number", where, text));
  }
  return v;
}

}  // namespace cad2skill
