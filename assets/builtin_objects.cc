#include "assets/builtin_objects.h"

#include <numbers>

#include "assets/primitives.h"

namespace cad2skill::assets {

std::vector<BuiltinObject> BuiltinObjects() {
  // Containers: 200 x 150 x 80 mm, 4 mm walls and floor. Pieces: shape-sorter blocks a few
  // centimetres across, 25 mm tall (the cuboid 50 mm).
  const Eigen::Vector3d box_size(200, 150, 80);
  return {
      {"grayBox", "gray_box.obj", MakeOpenBox(box_size, 4, 4), {0.42, 0.42, 0.42}},
      {"blueBox", "blue_box.obj", MakeOpenBox(box_size, 4, 4), {0.06, 0.18, 0.62}},
      {"cuboid", "cuboid.obj", MakeBox({25, 25, 50}), {0.72, 0.08, 0.06}},
      {"parallelogram",
       "parallelogram.obj",
       MakePrism(Parallelogram(40, 25, std::numbers::pi / 3), 25),
       {0.08, 0.50, 0.14}},
      {"star", "star.obj", MakePrism(StarPolygon(5, 22, 10), 25), {0.85, 0.68, 0.04}},
      {"octagon",
       "octagon.obj",
       MakePrism(RegularPolygon(8, 18, std::numbers::pi / 8), 25),
       {0.88, 0.36, 0.04}},
  };
}

}  // namespace cad2skill::assets
