// Whole-string number parsing for the text formats we read (CSV cells, file names, JSON keys,
// config paths): std::stoi and friends accept "12abc" and throw a bare "stoi" for "99999999999".
#pragma once

#include <string_view>

namespace cad2skill {

// The integer `text` spells exactly (an optional sign, then digits), within [lo, hi]; else an
// Error "WHERE: 'TEXT' is not a whole number in [lo, hi]".
long long ParseInteger(std::string_view text, std::string_view where, long long lo, long long hi);

// The finite number `text` spells exactly; else an Error "WHERE: 'TEXT' is not a number".
double ParseNumber(std::string_view text, std::string_view where);

}  // namespace cad2skill
