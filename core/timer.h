// Wall-clock seconds for the per-stage splits that commands and benchmarks report.
#pragma once

#include <chrono>

namespace cad2skill {

using SteadyClock = std::chrono::steady_clock;

// Seconds from `start` to now.
inline double SecondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

}  // namespace cad2skill
