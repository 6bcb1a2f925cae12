#include "annotate/obb.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill::annotate {
namespace {

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Andrew's monotone chain; counter-clockwise (in a y-up sense), no repeated points.
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

template <typename Pred>
std::optional<OrientedBox> BoxOfPixels(int w, int h, Pred&& set) {
  // Only the corners of pixels on each row's ends matter for the hull.
  std::vector<Eigen::Vector2d> pts;
  for (int y = 0; y < h; ++y) {
    int first = -1, last = -1;
    for (int x = 0; x < w; ++x) {
      if (!set(x, y)) continue;
      if (first < 0) first = x;
      last = x;
    }
    if (first < 0) continue;
    pts.emplace_back(first, y);
    pts.emplace_back(first, y + 1);
    pts.emplace_back(last + 1, y);
    pts.emplace_back(last + 1, y + 1);
  }
  if (pts.empty()) return std::nullopt;
  return MinAreaRect(pts);
}

}  // namespace

OrientedBox MinAreaRect(const std::vector<Eigen::Vector2d>& points) {
  if (points.empty()) throw Error("min-area rectangle of an empty point set");
  const auto hull = ConvexHull(points);
  OrientedBox best;
  if (hull.size() == 1) {
    best.center = hull[0];
    return best;
  }
  double best_area = std::numeric_limits<double>::infinity();
  // Each hull edge in turn as a side of the rectangle.
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d e = hull[(i + 1) % hull.size()] - hull[i];
    if (e.norm() == 0) continue;
    const Eigen::Vector2d u = e.normalized(), v(-u.y(), u.x());
    double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin;
    for (const auto& p : hull) {
      umin = std::min(umin, p.dot(u));
      umax = std::max(umax, p.dot(u));
      vmin = std::min(vmin, p.dot(v));
      vmax = std::max(vmax, p.dot(v));
    }
    const double area = (umax - umin) * (vmax - vmin);
    if (area < best_area - 1e-12) {
      best_area = area;
      best.width = umax - umin;
      best.height = vmax - vmin;
      best.angle_rad = std::atan2(u.y(), u.x());
      best.center = 0.5 * (umin + umax) * u + 0.5 * (vmin + vmax) * v;
    }
  }
  return best;
}

std::optional<OrientedBox> MaskOrientedBox(const Image<std::uint8_t>& mask) {
  return BoxOfPixels(mask.width(), mask.height(), [&](int x, int y) { return mask.at(x, y) > 0; });
}

std::optional<OrientedBox> IdOrientedBox(const Image<std::uint16_t>& ids, std::uint16_t id) {
  return BoxOfPixels(ids.width(), ids.height(), [&](int x, int y) { return ids.at(x, y) == id; });
}

std::vector<std::optional<OrientedBox>> IdOrientedBoxes(const Image<std::uint16_t>& ids,
                                                        std::uint16_t max_id) {
  // Per id, the points BoxOfPixels makes, in its order: row by row, each row's first and last.
  std::vector<std::vector<Eigen::Vector2d>> pts(max_id);
  std::vector<int> first(static_cast<std::size_t>(max_id) + 1, -1), last(first.size(), -1);
  std::vector<std::uint16_t> seen;  // the ids of this row, in no order
  for (int y = 0; y < ids.height(); ++y) {
    for (int x = 0; x < ids.width(); ++x) {
      const std::uint16_t id = ids.at(x, y);
      if (id == 0 || id > max_id) continue;
      if (first[id] < 0) {
        first[id] = x;
        seen.push_back(id);
      }
      last[id] = x;
    }
    for (const std::uint16_t id : seen) {
      auto& p = pts[id - 1u];
      p.emplace_back(first[id], y);
      p.emplace_back(first[id], y + 1);
      p.emplace_back(last[id] + 1, y);
      p.emplace_back(last[id] + 1, y + 1);
      first[id] = last[id] = -1;
    }
    seen.clear();
  }
  std::vector<std::optional<OrientedBox>> boxes(max_id);
  for (std::size_t k = 0; k < pts.size(); ++k)
    if (!pts[k].empty()) boxes[k] = MinAreaRect(pts[k]);
  return boxes;
}

std::string YoloObbLine(int class_id, const OrientedBox& box, int image_width, int image_height) {
  std::string line = std::to_string(class_id);
  for (const auto& c : box.Corners()) {
    const double x = std::clamp(c.x() / image_width, 0.0, 1.0);
    const double y = std::clamp(c.y() / image_height, 0.0, 1.0);
    line += fmt::format(" {:.6f} {:.6f}", x, y);
  }
  return line;
}

YoloObbLabel ParseYoloObbLine(const std::string& line, const std::string& where) {
  std::istringstream in(line);
  std::vector<std::string> tokens;
  for (std::string t; in >> t;) tokens.push_back(t);
  if (tokens.size() != 9) {
    throw Error(fmt::format("{}: expected 9 values (class x1 y1 ... x4 y4), got {}: '{}'", where,
                            tokens.size(), line));
  }
  YoloObbLabel label;
  try {
    std::size_t used = 0;
    label.class_id = std::stoi(tokens[0], &used);
    if (used != tokens[0].size() || label.class_id < 0) throw std::invalid_argument("class");
    for (int k = 0; k < 4; ++k) {
      label.corners[k] =
          Eigen::Vector2d(std::stod(tokens[1 + 2 * k]), std::stod(tokens[2 + 2 * k]));
      if (!(label.corners[k].array() >= 0).all() || !(label.corners[k].array() <= 1).all()) {
        throw std::out_of_range("corner");
      }
    }
  } catch (const std::exception&) {
    throw Error(
        fmt::format("{}: not a valid YOLO-OBB line (class must be a non-negative integer, "
                    "corners numbers in [0, 1]): '{}'",
                    where, line));
  }
  return label;
}

}  // namespace cad2skill::annotate
