#include "core/mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>
#include <unordered_map>

namespace cad2skill {

AxisBox Bounds(const Mesh& mesh) {
  AxisBox box;
  for (const auto& p : mesh.positions) box.Extend(p.cast<double>());
  return box;
}

double SignedVolume(const Mesh& mesh) {
  double six_v = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.positions[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions[t[2]].cast<double>();
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

MassProperties ComputeMassProperties(const Mesh& mesh, double mass_kg) {
  // Sum over the tetrahedra (origin, a, b, c) of the volume, first moment and second moment
  // integral of x x^T, which for such a tetrahedron is det/120 (aa' + bb' + cc' + ss'), s = a+b+c.
  // Use a reference point inside the bounds to keep the sums well conditioned.
  const Eigen::Vector3d ref = Bounds(mesh).Center();
  double volume = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>() - ref;
    const Eigen::Vector3d b = mesh.positions[t[1]].cast<double>() - ref;
    const Eigen::Vector3d c = mesh.positions[t[2]].cast<double>() - ref;
    const double det = a.dot(b.cross(c));
    const Eigen::Vector3d s = a + b + c;
    volume += det / 6.0;
    first += det / 24.0 * s;
    second += det / 120.0 *
              (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  MassProperties mp;
  mp.volume = volume;
  if (std::abs(volume) < 1e-18) return mp;
  const Eigen::Vector3d com = first / volume;
  const Eigen::Matrix3d second_com = second - volume * com * com.transpose();
  const double density = mass_kg / volume;
  mp.center_of_mass = com + ref;
  mp.inertia_about_com = density * (second_com.trace() * Eigen::Matrix3d::Identity() - second_com);
  return mp;
}

std::size_t CountBoundaryEdges(const Mesh& mesh) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      int a = t[e], b = t[(e + 1) % 3];
      if (a > b) std::swap(a, b);
      ++uses[{a, b}];
    }
  }
  std::size_t bad = 0;
  for (const auto& [edge, n] : uses) bad += (n != 2);
  return bad;
}

std::size_t RemoveDegenerateTriangles(Mesh& mesh, double min_area_m2) {
  const std::size_t before = mesh.triangles.size();
  const bool has_materials = mesh.triangle_materials.size() == before;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < before; ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.positions[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions[t[2]].cast<double>();
    if (0.5 * (b - a).cross(c - a).norm() <= min_area_m2) continue;
    mesh.triangles[kept] = t;
    if (has_materials) mesh.triangle_materials[kept] = mesh.triangle_materials[i];
    ++kept;
  }
  mesh.triangles.resize(kept);
  if (has_materials) mesh.triangle_materials.resize(kept);
  return before - kept;
}

Mesh WeldVertices(const Mesh& mesh, double tolerance_m) {
  // Hash on a grid of cell size `tolerance_m`; vertices in the same cell merge.
  Mesh out;
  std::map<std::tuple<long long, long long, long long>, int> cell_to_index;
  std::vector<int> remap(mesh.positions.size());
  const bool has_n = mesh.normals.size() == mesh.positions.size();
  const bool has_uv = mesh.uvs.size() == mesh.positions.size();
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>() / tolerance_m;
    const auto key = std::make_tuple(std::llround(p.x()), std::llround(p.y()), std::llround(p.z()));
    auto [it, inserted] = cell_to_index.try_emplace(key, static_cast<int>(out.positions.size()));
    if (inserted) {
      out.positions.push_back(mesh.positions[i]);
      if (has_n) out.normals.push_back(mesh.normals[i]);
      if (has_uv) out.uvs.push_back(mesh.uvs[i]);
    }
    remap[i] = it->second;
  }
  out.triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles)
    out.triangles.emplace_back(remap[t[0]], remap[t[1]], remap[t[2]]);
  out.triangle_materials = mesh.triangle_materials;
  return out;
}

void AppendMesh(Mesh& mesh, const Mesh& other) {
  const int offset = static_cast<int>(mesh.positions.size());
  const bool keep_n = mesh.normals.size() == mesh.positions.size() &&
                      other.normals.size() == other.positions.size();
  const bool keep_uv =
      mesh.uvs.size() == mesh.positions.size() && other.uvs.size() == other.positions.size();
  mesh.positions.insert(mesh.positions.end(), other.positions.begin(), other.positions.end());
  if (keep_n) {
    mesh.normals.insert(mesh.normals.end(), other.normals.begin(), other.normals.end());
  } else {
    mesh.normals.clear();
  }
  if (keep_uv) {
    mesh.uvs.insert(mesh.uvs.end(), other.uvs.begin(), other.uvs.end());
  } else {
    mesh.uvs.clear();
  }
  const bool keep_materials = mesh.triangle_materials.size() == mesh.triangles.size() &&
                              other.triangle_materials.size() == other.triangles.size();
  for (const auto& t : other.triangles)
    mesh.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  if (keep_materials) {
    mesh.triangle_materials.insert(mesh.triangle_materials.end(), other.triangle_materials.begin(),
                                   other.triangle_materials.end());
  } else {
    mesh.triangle_materials.clear();
  }
}

void ComputeVertexNormals(Mesh& mesh) {
  std::vector<Eigen::Vector3d> acc(mesh.positions.size(), Eigen::Vector3d::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.positions[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions[t[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a);  // length = 2 * area
    for (int k = 0; k < 3; ++k) acc[t[k]] += n;
  }
  mesh.normals.resize(mesh.positions.size());
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const double len = acc[i].norm();
    mesh.normals[i] =
        len > 0 ? Eigen::Vector3f((acc[i] / len).cast<float>()) : Eigen::Vector3f::UnitZ();
  }
}

double RayMeshDistance(const Mesh& mesh, const Eigen::Vector3d& origin,
                       const Eigen::Vector3d& direction, double min_t, double parallel_eps) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[static_cast<std::size_t>(t[0])].cast<double>();
    const Eigen::Vector3d e1 = mesh.positions[static_cast<std::size_t>(t[1])].cast<double>() - a;
    const Eigen::Vector3d e2 = mesh.positions[static_cast<std::size_t>(t[2])].cast<double>() - a;
    const Eigen::Vector3d p = direction.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < parallel_eps) continue;
    const Eigen::Vector3d s = origin - a;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = direction.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double dist = e2.dot(q) / det;
    if (dist > min_t && dist < best) best = dist;
  }
  return best;
}

}  // namespace cad2skill
