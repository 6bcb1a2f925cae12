#pragma once

namespace cad2skill {

inline constexpr const char* kVersion = "0.1.0";

}  // namespace cad2skill
