#include "physics_drop/convex_decomposition.h"

#include <hacdHACD.h>

#include "core/error.h"

namespace cad2skill::physics_drop {

std::vector<std::vector<Eigen::Vector3d>> DecomposeConvex(const Mesh& input) {
  const double size = Bounds(input).Size().maxCoeff();
  const Mesh mesh = WeldVertices(input, std::max(1e-9, size * 1e-6));
  std::vector<HACD::Vec3<HACD::Real>> points;
  std::vector<HACD::Vec3<long>> triangles;
  for (const auto& p : mesh.positions) points.emplace_back(p.x(), p.y(), p.z());
  for (const auto& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);

  HACD::HACD hacd;
  hacd.SetPoints(points.data());
  hacd.SetNPoints(points.size());
  hacd.SetTriangles(triangles.data());
  hacd.SetNTriangles(triangles.size());
  hacd.SetCompacityWeight(0.1);
  hacd.SetVolumeWeight(0.0);
  hacd.SetNClusters(2);
  hacd.SetNVerticesPerCH(100);
  hacd.SetConcavity(20);
  hacd.SetAddExtraDistPoints(true);
  hacd.SetAddNeighboursDistPoints(true);
  hacd.SetAddFacesPoints(true);
  if (!hacd.Compute()) throw Error("convex decomposition (HACD) failed");

  std::vector<std::vector<Eigen::Vector3d>> parts;
  for (std::size_t c = 0; c < hacd.GetNClusters(); ++c) {
    const std::size_t np = hacd.GetNPointsCH(c);
    const std::size_t nt = hacd.GetNTrianglesCH(c);
    std::vector<HACD::Vec3<HACD::Real>> ch_points(np);
    std::vector<HACD::Vec3<long>> ch_triangles(nt);
    hacd.GetCH(c, ch_points.data(), ch_triangles.data());
    std::vector<Eigen::Vector3d> part;
    for (const auto& p : ch_points) part.emplace_back(p.X(), p.Y(), p.Z());
    if (part.size() >= 4) parts.push_back(std::move(part));
  }
  if (parts.empty()) throw Error("convex decomposition (HACD) produced no parts");
  return parts;
}

}  // namespace cad2skill::physics_drop
