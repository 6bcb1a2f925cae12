// Test helper: an oriented box from centre, size and angle in one expression.
#pragma once

#include "core/oriented_box.h"

namespace cad2skill::testing {

inline OrientedBox Obb(double cx, double cy, double w, double h, double angle_rad = 0) {
  OrientedBox b;
  b.center = {cx, cy};
  b.width = w;
  b.height = h;
  b.angle_rad = angle_rad;
  return b;
}

}  // namespace cad2skill::testing
