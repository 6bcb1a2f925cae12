// Private to physics_drop/: approximate convex decomposition of a concave closed mesh with
// HACD (Bullet extras), so that an open box collides as its walls, not as a filled block.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/mesh.h"

namespace cad2skill::physics_drop {

// The vertices of each convex part. Throws Error when the decomposition fails.
std::vector<std::vector<Eigen::Vector3d>> DecomposeConvex(const Mesh& mesh);

}  // namespace cad2skill::physics_drop
