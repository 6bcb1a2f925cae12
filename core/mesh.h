// Triangle meshes in metres, in the object's own frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cad2skill {

struct Mesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;  // empty, or one per position
  std::vector<Eigen::Vector2f> uvs;      // empty, or one per position
  std::vector<Eigen::Vector3i> triangles;
  // Empty, or one per triangle: the file's material the triangle uses (an index into the
  // loader's `LoadReport::materials`), so a multi-material part keeps its parts.
  std::vector<std::uint32_t> triangle_materials;

  std::size_t NumTriangles() const { return triangles.size(); }
};

struct AxisBox {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  void Extend(const Eigen::Vector3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  Eigen::Vector3d Size() const { return max - min; }
  Eigen::Vector3d Center() const { return 0.5 * (min + max); }
  bool Empty() const { return !(min.array() <= max.array()).all(); }
};

AxisBox Bounds(const Mesh& mesh);

// Signed volume by the divergence theorem; meaningful for closed, consistently wound meshes
// (positive when the triangles wind counter-clockwise seen from outside).
double SignedVolume(const Mesh& mesh);

// Mass properties of the solid a closed mesh bounds, with uniform density and the given mass.
struct MassProperties {
  double volume = 0;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_about_com = Eigen::Matrix3d::Zero();  // kg m^2
};
MassProperties ComputeMassProperties(const Mesh& mesh, double mass_kg);

// Number of edges used by exactly one triangle, or by more than two (0 for a closed manifold).
std::size_t CountBoundaryEdges(const Mesh& mesh);

// Removes triangles with repeated vertex indices or (near) zero area. Returns how many went.
std::size_t RemoveDegenerateTriangles(Mesh& mesh, double min_area_m2 = 1e-14);

// Merges vertices closer than `tolerance_m` (positions only; normals and uvs of the kept vertex
// stay; triangle materials are kept). Used before topology checks on formats that store unshared
// vertices (STL).
Mesh WeldVertices(const Mesh& mesh, double tolerance_m);

// Appends `other` to `mesh` (drops normals/uvs/triangle materials of both if either lacks them).
void AppendMesh(Mesh& mesh, const Mesh& other);

// Smooth per-vertex normals from area-weighted face normals.
void ComputeVertexNormals(Mesh& mesh);

// Distance along `direction` from `origin` (mesh frame) to the nearest triangle hit beyond
// `min_t` (Moller-Trumbore, both faces), or +infinity when none is. Triangles whose determinant
// is under `parallel_eps` in magnitude (the ray runs along them) are skipped.
double RayMeshDistance(const Mesh& mesh, const Eigen::Vector3d& origin,
                       const Eigen::Vector3d& direction, double min_t, double parallel_eps = 1e-18);

}  // namespace cad2skill
