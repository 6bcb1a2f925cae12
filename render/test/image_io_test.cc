#include "render/image_io.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include <gtest/gtest.h>

namespace cad2skill::render {
namespace {

std::uint8_t Formula(float x) {
  return static_cast<std::uint8_t>(std::lround(255.f * std::clamp(DisplayValue(x), 0.f, 1.f)));
}

// The threshold table gives the formula's byte on every float from 0 to 1e6 (1.2 billion; the
// formula itself steps back a little near some steps, which the table must follow), and at the
// edges: NaN, negatives, huge values.
TEST(DisplayByte, IsTheFormulasByteOnEveryFloat) {
  const std::uint32_t end = std::bit_cast<std::uint32_t>(1e6f);
  std::uint64_t differ = 0, steps_back = 0;
  int previous = 0;
  for (std::uint32_t u = 0; u <= end; ++u) {
    const float x = std::bit_cast<float>(u);
    const int f = Formula(x);
    steps_back += f < previous;
    previous = f;
    if (DisplayByte(x) != f && differ++ < 5)
      ADD_FAILURE() << x << ": " << int(DisplayByte(x)) << " vs the formula's " << f;
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(previous, 255);
  RecordProperty("formula_steps_back", static_cast<int>(steps_back));
  EXPECT_EQ(DisplayByte(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(DisplayByte(-1.f), 0);
  EXPECT_EQ(DisplayByte(-std::numeric_limits<float>::infinity()), 0);
  EXPECT_EQ(DisplayByte(1e30f), 255);
  EXPECT_EQ(DisplayByte(std::numeric_limits<float>::infinity()), 255);
}

}  // namespace
}  // namespace cad2skill::render
