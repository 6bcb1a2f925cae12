#include "assets/shapes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "assets/primitives.h"
#include "core/error.h"

namespace cad2skill::assets {
namespace {

using Polygon = std::vector<Eigen::Vector2d>;
constexpr double kPi = std::numbers::pi;

// Angles for a tube's loops: n uniform ones plus the corners of both polygons (so that corners
// stay sharp), sorted, within [0, 2 pi).
std::vector<double> LoopAngles(int n, const Polygon& a, const Polygon& b) {
  std::vector<double> angles;
  for (int i = 0; i < n; ++i) angles.push_back(2 * kPi * i / n);
  for (const Polygon* p : {&a, &b}) {
    for (const auto& v : *p) {
      double t = std::atan2(v.y(), v.x());
      if (t < 0) t += 2 * kPi;
      angles.push_back(t);
    }
  }
  std::sort(angles.begin(), angles.end());
  std::vector<double> out;
  for (const double t : angles) {
    if (out.empty() || t - out.back() > 1e-6) out.push_back(t);
  }
  if (2 * kPi - out.back() + out.front() <= 1e-6) out.pop_back();
  return out;
}

Mesh Tube(const Polygon& outer, const Polygon& inner, double height) {
  const auto angles = LoopAngles(72, outer, inner);
  return MakeTube(LoopAtAngles(outer, angles), LoopAtAngles(inner, angles), height);
}

Polygon Rectangle(double w, double h) {
  return {{-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}};
}

// A random polygon of 5-9 vertices, star-shaped around the origin (angles jittered, radii
// random), so simple by construction.
Polygon RandomPolygon(Rng& rng) {
  const int n = static_cast<int>(rng.UniformInt(5, 9));
  const double r0 = rng.Uniform(14, 32);
  Polygon p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * (i + rng.Uniform(-0.3, 0.3)) / n;
    const double r = r0 * rng.Uniform(0.55, 1.0);
    p.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return p;
}

Polygon Gear(int teeth, double outer_r, double root_r) {
  Polygon p;
  for (int i = 0; i < teeth; ++i) {
    const double a = 2 * kPi * i / teeth, s = 2 * kPi / teeth;
    for (const auto& [f, r] : {std::pair{0.0, root_r}, std::pair{0.15, outer_r},
                               std::pair{0.45, outer_r}, std::pair{0.6, root_r}}) {
      p.emplace_back(r * std::cos(a + f * s), r * std::sin(a + f * s));
    }
  }
  return p;
}

// A box of `size` standing on z = 0.
Mesh BoxOnFloor(const Eigen::Vector3d& size) {
  Mesh m = MakeBox(size);
  const auto bottom = static_cast<float>(Bounds(m).min.z());
  for (auto& p : m.positions) p.z() -= bottom;
  return m;
}

// The solid swept by the polygon `profile` of (radius, z) points, counter-clockwise in that
// plane and from the axis (r = 0) back to it, turned once about the z axis in `segments` steps.
Mesh Revolve(const Polygon& profile, int segments) {
  Mesh m;
  const auto at = [&](const Eigen::Vector2d& p, int i) {
    const double a = 2 * kPi * (i % segments) / segments;
    return Eigen::Vector3f(static_cast<float>(p.x() * std::cos(a)),
                           static_cast<float>(p.x() * std::sin(a)), static_cast<float>(p.y()));
  };
  const auto add = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                       const Eigen::Vector3f& c) {
    const int base = static_cast<int>(m.positions.size());
    m.positions.insert(m.positions.end(), {a, b, c});
    m.triangles.emplace_back(base, base + 1, base + 2);
  };
  for (std::size_t j = 0; j + 1 < profile.size(); ++j) {
    const Eigen::Vector2d &p = profile[j], &q = profile[j + 1];
    for (int i = 0; i < segments; ++i) {
      // The quad p(i), p(i + 1), q(i + 1), q(i); a point on the axis makes it a triangle.
      if (p.x() > 0) add(at(p, i), at(p, i + 1), at(q, i + 1));
      if (q.x() > 0) add(at(p, i), at(q, i + 1), at(q, i));
    }
  }
  return m;
}

}  // namespace

const std::vector<std::string>& ShapeFamilies(ShapeSet set) {
  static const std::vector<std::string> pretrain = {
      "box",       "cylinder",        "ring", "nut", "star", "polygon", "l_profile", "t_profile",
      "u_channel", "plate_with_hole", "tray", "bin", "block"};
  static const std::vector<std::string> transfer = {"cross", "z_profile", "gear", "frustum",
                                                    "pyramid"};
  return set == ShapeSet::kPretrain ? pretrain : transfer;
}

bool IsLargeFamily(std::string_view family) {
  return family == "tray" || family == "bin" || family == "block";
}

ShapeSet ParseShapeSet(std::string_view name) {
  if (name == "pretrain") return ShapeSet::kPretrain;
  if (name == "transfer") return ShapeSet::kTransfer;
  throw UsageError(fmt::format("unknown shape set '{}': pretrain or transfer", name));
}

Mesh MakeShape(std::string_view family, Rng& rng) {
  const double depth = rng.Uniform(6, 30);  // extrusion length of the profiles
  if (family == "box")
    return BoxOnFloor({rng.Uniform(15, 70), rng.Uniform(15, 70), rng.Uniform(8, 40)});
  if (family == "cylinder")
    return MakePrism(RegularPolygon(48, rng.Uniform(8, 30)), rng.Uniform(10, 60));
  if (family == "ring") {
    const double r = rng.Uniform(15, 35);
    return Tube(RegularPolygon(48, r), RegularPolygon(48, r * rng.Uniform(0.45, 0.75)),
                rng.Uniform(5, 20));
  }
  if (family == "nut") {
    const double r = rng.Uniform(10, 25);
    return Tube(RegularPolygon(6, r), RegularPolygon(48, r * rng.Uniform(0.35, 0.55)),
                rng.Uniform(6, 18));
  }
  if (family == "star") {
    const int points = static_cast<int>(rng.UniformInt(4, 8));
    const double r = rng.Uniform(15, 35);
    return MakePrism(StarPolygon(points, r, r * rng.Uniform(0.4, 0.7)), rng.Uniform(6, 20));
  }
  if (family == "polygon") return MakeExtrusion(RandomPolygon(rng), rng.Uniform(6, 30));
  if (family == "l_profile") {
    const double a = rng.Uniform(25, 60), b = rng.Uniform(25, 60), t = rng.Uniform(6, 15);
    return MakeExtrusion({{0, 0}, {a, 0}, {a, t}, {t, t}, {t, b}, {0, b}}, depth);
  }
  if (family == "t_profile") {
    const double w = rng.Uniform(30, 60), s = rng.Uniform(20, 45), t = rng.Uniform(6, 12),
                 ts = rng.Uniform(6, 14);
    return MakeExtrusion({{-ts / 2, 0},
                          {ts / 2, 0},
                          {ts / 2, s},
                          {w / 2, s},
                          {w / 2, s + t},
                          {-w / 2, s + t},
                          {-w / 2, s},
                          {-ts / 2, s}},
                         depth);
  }
  if (family == "u_channel") {
    const double w = rng.Uniform(25, 55), h = rng.Uniform(18, 40), t = rng.Uniform(5, 10);
    return MakeExtrusion({{0, 0}, {w, 0}, {w, h}, {w - t, h}, {w - t, t}, {t, t}, {t, h}, {0, h}},
                         depth);
  }
  if (family == "plate_with_hole") {
    const double w = rng.Uniform(30, 70), h = rng.Uniform(30, 70);
    const double r = std::min(w, h) * rng.Uniform(0.15, 0.35);
    return Tube(Rectangle(w, h), RegularPolygon(48, r), rng.Uniform(4, 10));
  }
  if (family == "cross") {
    const double l = rng.Uniform(18, 35), t = rng.Uniform(7, 14);
    const double h = t / 2;
    return MakeExtrusion({{-h, -l},
                          {h, -l},
                          {h, -h},
                          {l, -h},
                          {l, h},
                          {h, h},
                          {h, l},
                          {-h, l},
                          {-h, h},
                          {-l, h},
                          {-l, -h},
                          {-h, -h}},
                         depth);
  }
  if (family == "z_profile") {
    const double f = rng.Uniform(18, 35), hh = rng.Uniform(25, 50), t = rng.Uniform(5, 10);
    return MakeExtrusion(
        {{0, 0}, {f, 0}, {f, t}, {t, t}, {t, hh}, {t - f, hh}, {t - f, hh - t}, {0, hh - t}},
        depth);
  }
  if (family == "gear") {
    const double r = rng.Uniform(15, 35);
    const int teeth = static_cast<int>(rng.UniformInt(8, 16));
    return Tube(Gear(teeth, r, r * 0.82), RegularPolygon(48, r * rng.Uniform(0.2, 0.4)),
                rng.Uniform(5, 15));
  }
  if (family == "frustum") {
    const double r = rng.Uniform(12, 30);
    return MakeLoft(RegularPolygon(48, r), RegularPolygon(48, r * rng.Uniform(0.3, 0.7)),
                    rng.Uniform(12, 40));
  }
  if (family == "pyramid") {
    const double r = rng.Uniform(15, 35);
    return MakeLoft(RegularPolygon(4, r, kPi / 4), RegularPolygon(4, r * 0.08, kPi / 4),
                    rng.Uniform(15, 40));
  }
  if (family == "tray") {
    return MakeOpenBox({rng.Uniform(120, 320), rng.Uniform(90, 240), rng.Uniform(30, 140)},
                       rng.Uniform(3, 12), rng.Uniform(3, 12));
  }
  if (family == "bin") {
    // An open cylinder: the wall and floor's cross-section turned about the z axis.
    const double r = rng.Uniform(50, 150), wall = rng.Uniform(3, 10), floor = rng.Uniform(3, 10);
    const double h = rng.Uniform(40, 160);
    return Revolve({{0, 0}, {r, 0}, {r, h}, {r - wall, h}, {r - wall, floor}, {0, floor}}, 72);
  }
  if (family == "block")
    return BoxOnFloor({rng.Uniform(80, 250), rng.Uniform(80, 250), rng.Uniform(40, 160)});
  throw Error(fmt::format("unknown shape family '{}'", family));
}

}  // namespace cad2skill::assets
