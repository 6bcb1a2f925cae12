// The paper's six objects, built from their dimensions. The mesh files under
// assets/objects/ are written from these by the make_builtin_objects tool and checked
// against them by a test.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace cad2skill::assets {

struct BuiltinObject {
  std::string name;  // class name in configs/paper.yaml
  std::string file;  // file name under assets/objects/
  Mesh mesh_mm;      // millimetres, as a CAD export would be
  std::array<double, 3> color;
};

// grayBox, blueBox, cuboid, parallelogram, star, octagon (the paper's order).
std::vector<BuiltinObject> BuiltinObjects();

}  // namespace cad2skill::assets
