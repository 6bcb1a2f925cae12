#include "assets/primitives.h"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "core/io.h"

namespace cad2skill::assets {
namespace {

// Adds a planar convex-or-star-shaped polygon face (vertices in order, counter-clockwise seen
// from where `normal` points) as a fan around its centroid.
void AddFace(Mesh& m, const std::vector<Eigen::Vector3d>& poly) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < poly.size(); ++i) n += poly[i].cross(poly[(i + 1) % poly.size()]);
  n.normalize();
  const int base = static_cast<int>(m.positions.size());
  if (poly.size() == 3 || poly.size() == 4) {
    for (const auto& p : poly) {
      m.positions.push_back(p.cast<float>());
      m.normals.push_back(n.cast<float>());
    }
    m.triangles.emplace_back(base, base + 1, base + 2);
    if (poly.size() == 4) m.triangles.emplace_back(base, base + 2, base + 3);
    return;
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : poly) c += p;
  c /= static_cast<double>(poly.size());
  m.positions.push_back(c.cast<float>());
  m.normals.push_back(n.cast<float>());
  for (const auto& p : poly) {
    m.positions.push_back(p.cast<float>());
    m.normals.push_back(n.cast<float>());
  }
  const int k = static_cast<int>(poly.size());
  for (int i = 0; i < k; ++i) m.triangles.emplace_back(base, base + 1 + i, base + 1 + (i + 1) % k);
}

void AddQuad(Mesh& m, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
             const Eigen::Vector3d& d) {
  AddFace(m, {a, b, c, d});
}

}  // namespace

Mesh MakeBox(const Eigen::Vector3d& size) {
  const Eigen::Vector2d h = size.head<2>() / 2;
  std::vector<Eigen::Vector2d> rect = {
      {-h.x(), -h.y()}, {h.x(), -h.y()}, {h.x(), h.y()}, {-h.x(), h.y()}};
  Mesh m = MakePrism(rect, size.z());
  for (auto& p : m.positions) p.z() -= static_cast<float>(size.z() / 2);
  return m;
}

Mesh MakePrism(const std::vector<Eigen::Vector2d>& polygon, double height) {
  Mesh m;
  std::vector<Eigen::Vector3d> bottom, top;
  for (auto it = polygon.rbegin(); it != polygon.rend(); ++it)
    bottom.emplace_back(it->x(), it->y(), 0);
  for (const auto& p : polygon) top.emplace_back(p.x(), p.y(), height);
  AddFace(m, bottom);
  AddFace(m, top);
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = polygon[i];
    const auto& q = polygon[(i + 1) % n];
    AddQuad(m, {p.x(), p.y(), 0}, {q.x(), q.y(), 0}, {q.x(), q.y(), height},
            {p.x(), p.y(), height});
  }
  return m;
}

Mesh MakeOpenBox(const Eigen::Vector3d& outer, double wall, double floor) {
  Mesh m;
  const double X = outer.x() / 2, Y = outer.y() / 2, H = outer.z();
  const double x = X - wall, y = Y - wall, f = floor;
  // Outer bottom (facing down) and outer sides.
  AddQuad(m, {-X, -Y, 0}, {-X, Y, 0}, {X, Y, 0}, {X, -Y, 0});
  AddQuad(m, {-X, -Y, 0}, {X, -Y, 0}, {X, -Y, H}, {-X, -Y, H});
  AddQuad(m, {X, -Y, 0}, {X, Y, 0}, {X, Y, H}, {X, -Y, H});
  AddQuad(m, {X, Y, 0}, {-X, Y, 0}, {-X, Y, H}, {X, Y, H});
  AddQuad(m, {-X, Y, 0}, {-X, -Y, 0}, {-X, -Y, H}, {-X, Y, H});
  // Rim (facing up), between the outer and inner top edges.
  AddQuad(m, {-X, -Y, H}, {X, -Y, H}, {x, -y, H}, {-x, -y, H});
  AddQuad(m, {X, -Y, H}, {X, Y, H}, {x, y, H}, {x, -y, H});
  AddQuad(m, {X, Y, H}, {-X, Y, H}, {-x, y, H}, {x, y, H});
  AddQuad(m, {-X, Y, H}, {-X, -Y, H}, {-x, -y, H}, {-x, y, H});
  // Inner walls (facing the cavity) and the inner floor (facing up).
  AddQuad(m, {-x, -y, H}, {x, -y, H}, {x, -y, f}, {-x, -y, f});
  AddQuad(m, {x, -y, H}, {x, y, H}, {x, y, f}, {x, -y, f});
  AddQuad(m, {x, y, H}, {-x, y, H}, {-x, y, f}, {x, y, f});
  AddQuad(m, {-x, y, H}, {-x, -y, H}, {-x, -y, f}, {-x, y, f});
  AddQuad(m, {-x, -y, f}, {x, -y, f}, {x, y, f}, {-x, y, f});
  return m;
}

Mesh MakeSphere(double radius, int rings, int segments) {
  Mesh m;
  for (int r = 0; r <= rings; ++r) {
    const double theta = std::numbers::pi * r / rings;
    for (int s = 0; s <= segments; ++s) {
      const double phi = 2.0 * std::numbers::pi * s / segments;
      const Eigen::Vector3d n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                              std::cos(theta));
      m.positions.push_back((radius * n).cast<float>());
      m.normals.push_back(n.cast<float>());
    }
  }
  const int row = segments + 1;
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = r * row + s, b = a + row;
      if (r > 0) m.triangles.emplace_back(a, b, a + 1);
      if (r < rings - 1) m.triangles.emplace_back(a + 1, b, b + 1);
    }
  }
  return m;
}

std::vector<Eigen::Vector2d> RegularPolygon(int n, double r, double phase_rad) {
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < n; ++i) {
    const double a = phase_rad + 2.0 * std::numbers::pi * i / n;
    out.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return out;
}

std::vector<Eigen::Vector2d> StarPolygon(int points, double outer_r, double inner_r) {
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < 2 * points; ++i) {
    const double a = std::numbers::pi / 2 + std::numbers::pi * i / points;
    const double r = i % 2 == 0 ? outer_r : inner_r;
    out.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return out;
}

std::vector<Eigen::Vector2d> Parallelogram(double a, double b, double angle_rad) {
  const Eigen::Vector2d u(a, 0), v(b * std::cos(angle_rad), b * std::sin(angle_rad));
  const Eigen::Vector2d c = (u + v) / 2;
  return {-c, u - c, u + v - c, v - c};
}

void WriteObj(const Mesh& mesh, const std::filesystem::path& path) {
  std::string out = "# written by cad2skill\n";
  for (const auto& p : mesh.positions) out += fmt::format("v {} {} {}\n", p.x(), p.y(), p.z());
  const bool normals = mesh.normals.size() == mesh.positions.size();
  if (normals) {
    for (const auto& n : mesh.normals) out += fmt::format("vn {} {} {}\n", n.x(), n.y(), n.z());
  }
  for (const auto& t : mesh.triangles) {
    if (normals) {
      out += fmt::format("f {0}//{0} {1}//{1} {2}//{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    } else {
      out += fmt::format("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
  }
  WriteFileAtomic(path, out);
}

}  // namespace cad2skill::assets
