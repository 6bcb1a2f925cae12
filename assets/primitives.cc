#include "assets/primitives.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <numeric>

#include <fmt/format.h>

#include "core/error.h"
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

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

// Adds the planar polygon `poly` (at height z, counter-clockwise seen from above) triangulated
// by ear clipping, facing up (`up`) or down.
void AddCap(Mesh& m, const std::vector<Eigen::Vector2d>& poly, double z, bool up) {
  const int base = static_cast<int>(m.positions.size());
  const Eigen::Vector3f n(0, 0, up ? 1.0f : -1.0f);
  for (const auto& p : poly) {
    m.positions.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                             static_cast<float>(z));
    m.normals.push_back(n);
  }
  for (const auto& t : TriangulatePolygon(poly)) {
    if (up) {
      m.triangles.emplace_back(base + t[0], base + t[1], base + t[2]);
    } else {
      m.triangles.emplace_back(base + t[0], base + t[2], base + t[1]);
    }
  }
}

void AddSides(Mesh& m, const std::vector<Eigen::Vector2d>& bottom,
              const std::vector<Eigen::Vector2d>& top, double height, bool outward) {
  const std::size_t n = bottom.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = bottom[i];
    const auto& q = bottom[(i + 1) % n];
    const auto& pt = top[i];
    const auto& qt = top[(i + 1) % n];
    if (outward) {
      AddQuad(m, {p.x(), p.y(), 0}, {q.x(), q.y(), 0}, {qt.x(), qt.y(), height},
              {pt.x(), pt.y(), height});
    } else {
      AddQuad(m, {q.x(), q.y(), 0}, {p.x(), p.y(), 0}, {pt.x(), pt.y(), height},
              {qt.x(), qt.y(), height});
    }
  }
}

}  // namespace

double PolygonArea(const std::vector<Eigen::Vector2d>& polygon) {
  double a = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const auto& p = polygon[i];
    const auto& q = polygon[(i + 1) % polygon.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return a / 2;
}

std::vector<Eigen::Vector3i> TriangulatePolygon(const std::vector<Eigen::Vector2d>& polygon) {
  const int n = static_cast<int>(polygon.size());
  if (n < 3) throw Error(fmt::format("polygon has {} vertices; at least 3 needed", n));
  if (!(PolygonArea(polygon) > 0)) throw Error("polygon is not counter-clockwise (or has no area)");
  const double scale = std::sqrt(PolygonArea(polygon));
  const double eps = 1e-12 * scale * scale;
  std::vector<int> left(static_cast<std::size_t>(n));
  std::iota(left.begin(), left.end(), 0);
  std::vector<Eigen::Vector3i> out;
  const auto& P = polygon;
  while (left.size() > 3) {
    const std::size_t k = left.size();
    bool clipped = false;
    for (std::size_t i = 0; i < k && !clipped; ++i) {
      const int a = left[(i + k - 1) % k], b = left[i], c = left[(i + 1) % k];
      if (Cross(P[a], P[b], P[c]) <= eps) continue;  // reflex or flat corner: not an ear
      bool blocked = false;
      for (const int j : left) {
        if (j == a || j == b || j == c) continue;
        if (P[j] == P[a] || P[j] == P[b] || P[j] == P[c]) continue;
        if (Cross(P[a], P[b], P[j]) >= -eps && Cross(P[b], P[c], P[j]) >= -eps &&
            Cross(P[c], P[a], P[j]) >= -eps) {
          blocked = true;
          break;
        }
      }
      if (blocked) continue;
      out.emplace_back(a, b, c);
      left.erase(left.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
    }
    if (!clipped) throw Error(fmt::format("polygon of {} vertices is not simple (no ear left)", n));
  }
  out.emplace_back(left[0], left[1], left[2]);
  return out;
}

Mesh MakeExtrusion(const std::vector<Eigen::Vector2d>& polygon, double height) {
  std::vector<Eigen::Vector2d> ccw = polygon;
  if (PolygonArea(ccw) < 0) std::reverse(ccw.begin(), ccw.end());
  Mesh m;
  AddCap(m, ccw, 0, false);
  AddCap(m, ccw, height, true);
  AddSides(m, ccw, ccw, height, true);
  return m;
}

Mesh MakeTube(const std::vector<Eigen::Vector2d>& outer, const std::vector<Eigen::Vector2d>& inner,
              double height) {
  if (outer.size() != inner.size() || outer.size() < 3)
    throw Error(fmt::format("tube loops need the same vertex count (>= 3), got {} and {}",
                            outer.size(), inner.size()));
  Mesh m;
  const std::size_t n = outer.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& o0 = outer[i];
    const auto& o1 = outer[(i + 1) % n];
    const auto& i0 = inner[i];
    const auto& i1 = inner[(i + 1) % n];
    AddQuad(m, {o0.x(), o0.y(), height}, {o1.x(), o1.y(), height}, {i1.x(), i1.y(), height},
            {i0.x(), i0.y(), height});
    AddQuad(m, {i0.x(), i0.y(), 0}, {i1.x(), i1.y(), 0}, {o1.x(), o1.y(), 0}, {o0.x(), o0.y(), 0});
  }
  AddSides(m, outer, outer, height, true);
  AddSides(m, inner, inner, height, false);
  return m;
}

Mesh MakeLoft(const std::vector<Eigen::Vector2d>& bottom, const std::vector<Eigen::Vector2d>& top,
              double height) {
  if (bottom.size() != top.size() || bottom.size() < 3)
    throw Error(fmt::format("loft polygons need the same vertex count (>= 3), got {} and {}",
                            bottom.size(), top.size()));
  Mesh m;
  AddCap(m, bottom, 0, false);
  AddCap(m, top, height, true);
  AddSides(m, bottom, top, height, true);
  return m;
}

std::vector<Eigen::Vector2d> LoopAtAngles(const std::vector<Eigen::Vector2d>& polygon,
                                          const std::vector<double>& angles_rad) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(angles_rad.size());
  for (const double a : angles_rad) {
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    double best = -1;
    for (std::size_t i = 0; i < polygon.size(); ++i) {
      const Eigen::Vector2d& p = polygon[i];
      const Eigen::Vector2d e = polygon[(i + 1) % polygon.size()] - p;
      // Solve t d = p + s e for t > 0, s in [0, 1].
      const double den = d.x() * e.y() - d.y() * e.x();
      if (std::abs(den) < 1e-15) continue;
      const double t = (p.x() * e.y() - p.y() * e.x()) / den;
      const double s = (p.x() * d.y() - p.y() * d.x()) / den;
      if (t > 0 && s >= -1e-9 && s <= 1 + 1e-9) best = std::max(best, t);
    }
    if (best <= 0) throw Error("LoopAtAngles: the polygon does not surround the origin");
    out.push_back(best * d);
  }
  return out;
}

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

void WriteStl(const Mesh& mesh, const std::filesystem::path& path) {
  std::string out(80, '\0');
  const char header[] = "binary STL written by cad2skill";
  std::memcpy(out.data(), header, sizeof(header) - 1);
  const auto put = [&out](const void* p, std::size_t n) {
    out.append(static_cast<const char*>(p), n);
  };
  const auto count = static_cast<std::uint32_t>(mesh.triangles.size());
  put(&count, 4);
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.positions[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3f& b = mesh.positions[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3f& c = mesh.positions[static_cast<std::size_t>(t[2])];
    Eigen::Vector3f n = (b - a).cross(c - a);
    if (n.norm() > 0) n.normalize();
    const Eigen::Vector3f* corners[] = {&n, &a, &b, &c};
    for (const Eigen::Vector3f* v : corners) {
      const float xyz[3] = {v->x(), v->y(), v->z()};
      put(xyz, sizeof(xyz));
    }
    const std::uint16_t attribute = 0;
    put(&attribute, 2);
  }
  WriteFileAtomic(path, out);
}

}  // namespace cad2skill::assets
