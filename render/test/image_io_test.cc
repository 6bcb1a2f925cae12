#include "render/image_io.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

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

// The image form scales each value first and gives DisplayByte's byte, edges included; sizes
// that differ are refused.
TEST(DisplayBytes, IsDisplayByteOfTheScaledValues) {
  std::vector<float> linear;
  for (std::uint32_t u = 0; u <= std::bit_cast<std::uint32_t>(2e6f); u += 977)
    linear.push_back(std::bit_cast<float>(u));
  for (const float e : {-1.f, -0.f, std::numeric_limits<float>::quiet_NaN(),
                        std::numeric_limits<float>::infinity(), 1e30f})
    linear.push_back(e);
  for (const float scale : {1.f, 0.7f, 3.f}) {
    std::vector<std::uint8_t> out(linear.size());
    DisplayBytes(linear, scale, out);
    for (std::size_t i = 0; i < linear.size(); ++i)
      ASSERT_EQ(out[i], DisplayByte(linear[i] * scale)) << linear[i] << " * " << scale;
  }
  std::vector<std::uint8_t> short_out(linear.size() - 1);
  EXPECT_THROW(DisplayBytes(linear, 1.f, short_out), Error);
}

}  // namespace
}  // namespace cad2skill::render
