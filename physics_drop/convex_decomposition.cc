#include "physics_drop/convex_decomposition.h"

#include <hacdHACD.h>

#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "core/error.h"
#include "core/mesh.h"

namespace cad2skill::physics_drop {
namespace {

// Smallest extent of a point set over its principal directions.
double Thickness(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d axis = eig.eigenvectors().col(0);
  double lo = 0, hi = 0;
  for (const auto& p : points) {
    const double d = (p - mean).dot(axis);
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return hi - lo;
}

}  // namespace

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

  // HACD clusters surface triangles, so a thin wall can come back as a flat part (the outer
  // bottom of a box, say). Such a part is given back its thickness: it is extruded into the
  // solid, opposite its outward normal, as far as the surface behind it.
  const long* partition = hacd.GetPartition();
  std::vector<std::vector<Eigen::Vector3d>> parts;
  for (std::size_t c = 0; c < hacd.GetNClusters(); ++c) {
    const std::size_t np = hacd.GetNPointsCH(c);
    const std::size_t nt = hacd.GetNTrianglesCH(c);
    std::vector<HACD::Vec3<HACD::Real>> ch_points(np);
    std::vector<HACD::Vec3<long>> ch_triangles(nt);
    hacd.GetCH(c, ch_points.data(), ch_triangles.data());
    std::vector<Eigen::Vector3d> part;
    for (const auto& p : ch_points) part.emplace_back(p.X(), p.Y(), p.Z());
    if (part.size() < 3) continue;
    if (Thickness(part) < 1e-4 * size && partition != nullptr) {
      Eigen::Vector3d normal = Eigen::Vector3d::Zero(), center = Eigen::Vector3d::Zero();
      double area = 0;
      for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        if (partition[t] != static_cast<long>(c)) continue;
        const auto& tri = mesh.triangles[t];
        const Eigen::Vector3d a = mesh.positions[tri[0]].cast<double>();
        const Eigen::Vector3d b = mesh.positions[tri[1]].cast<double>();
        const Eigen::Vector3d d = mesh.positions[tri[2]].cast<double>();
        const Eigen::Vector3d n = (b - a).cross(d - a);
        normal += n;
        center += 0.5 * n.norm() * (a + b + d) / 3.0;
        area += 0.5 * n.norm();
      }
      if (area <= 0 || normal.norm() <= 0) continue;
      normal.normalize();
      center /= area;
      const double depth = RayMeshDistance(mesh, center, -normal, 1e-6 * size);
      if (std::isinf(depth)) continue;
      const std::size_t n = part.size();
      for (std::size_t i = 0; i < n; ++i) part.push_back(part[i] - depth * normal);
    }
    if (part.size() >= 4) parts.push_back(std::move(part));
  }
  if (parts.empty()) throw Error("convex decomposition (HACD) produced no parts");
  return parts;
}

}  // namespace cad2skill::physics_drop
