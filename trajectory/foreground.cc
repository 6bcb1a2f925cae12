#include "trajectory/foreground.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"

namespace cad2skill::trajectory {
namespace {

bool Valid(float z) { return z > 0 && std::isfinite(z); }

template <typename T>
T Median(std::vector<T>& v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  if (v.size() % 2 == 1) return v[m];
  const T hi = v[m];
  const T lo = *std::max_element(v.begin(), v.begin() + static_cast<long>(m));
  return static_cast<T>((lo + hi) / 2);
}

// A colour change that a shadow does not explain (with `shadows`: darker by a common factor with
// the same chromaticity is a shadow, the hand's on the table, not the hand).
bool ColourChanged(const std::uint8_t* c, const std::uint8_t* s, int threshold, bool shadows) {
  const int d = std::abs(c[0] - s[0]) + std::abs(c[1] - s[1]) + std::abs(c[2] - s[2]);
  if (d <= threshold) return false;
  if (!shadows) return true;
  const double sum_c = c[0] + c[1] + c[2], sum_s = s[0] + s[1] + s[2];
  if (sum_s > 30 && sum_c < 0.97 * sum_s && sum_c > 0.15 * sum_s) {
    double chroma = 0;
    for (int k = 0; k < 3; ++k) chroma += std::abs(c[k] / sum_c - s[k] / sum_s);
    if (chroma < 0.08) return false;
  }
  return true;
}

void CheckSize(const RgbdFrame& f, int w, int h) {
  if (f.rgb.width() != w || f.rgb.height() != h || f.rgb.channels() != 3 ||
      f.depth_m.width() != w || f.depth_m.height() != h)
    throw Error(fmt::format("foreground: frame of {}x{} colour and {}x{} depth, expected {}x{}",
                            f.rgb.width(), f.rgb.height(), f.depth_m.width(), f.depth_m.height(), w,
                            h));
}

}  // namespace

StaticScene BuildStaticScene(const std::vector<RgbdFrame>& frames) {
  if (frames.empty()) throw Error("foreground: a static scene needs at least one frame");
  const int w = frames[0].rgb.width(), h = frames[0].rgb.height();
  for (const auto& f : frames) CheckSize(f, w, h);
  StaticScene s;
  s.frames = static_cast<int>(frames.size());
  s.depth_m = Image<float>(w, h, 1, 0.f);
  s.sigma_m = Image<float>(w, h, 1, 0.f);
  s.stable = Image<std::uint8_t>(w, h, 1, 0);
  s.rgb = Image<std::uint8_t>(w, h, 3, 0);
  std::vector<float> z, dev;
  std::vector<int> ch;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      z.clear();
      for (const auto& f : frames)
        if (const float v = f.depth_m.at(x, y); Valid(v)) z.push_back(v);
      if (2 * z.size() >= frames.size() && !z.empty()) {
        const float m = Median(z);
        dev.clear();
        for (const float v : z) dev.push_back(std::abs(v - m));
        s.depth_m.at(x, y) = m;
        s.sigma_m.at(x, y) = 1.4826f * Median(dev);
        s.stable.at(x, y) = z.size() == frames.size();
      }
      for (int c = 0; c < 3; ++c) {
        ch.clear();
        for (const auto& f : frames) ch.push_back(f.rgb.at(x, y, c));
        s.rgb.at(x, y, c) = static_cast<std::uint8_t>(Median(ch));
      }
    }
  return s;
}

Image<std::uint8_t> ForegroundMask(const RgbdFrame& frame,
                                   const std::vector<const StaticScene*>& models,
                                   const ForegroundOptions& o,
                                   const std::vector<OrientedBox>& ignore) {
  if (models.empty()) throw Error("foreground: no static scene to compare with");
  const int w = models[0]->depth_m.width(), h = models[0]->depth_m.height();
  CheckSize(frame, w, h);
  cv::Mat mask(h, w, CV_8U, cv::Scalar(0));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float z = frame.depth_m.at(x, y);
      bool fg = true;
      for (const StaticScene* m : models) {
        const float zb = m->depth_m.at(x, y);
        bool here = false;
        if (Valid(z) && zb > 0) {
          const double margin = std::max(o.min_gap_m, o.noise_sigmas * m->sigma_m.at(x, y));
          here = z < zb - margin;
        } else {
          const bool dropout = !Valid(z) && m->stable.at(x, y);
          // A shadow keeps the depth of what it falls on: a lost stable reading is no shadow.
          here = ColourChanged(&frame.rgb.at(x, y, 0), &m->rgb.at(x, y, 0),
                               dropout ? o.dropout_color_threshold : o.color_threshold, !dropout);
        }
        fg = fg && here;
      }
      if (fg) mask.at<std::uint8_t>(y, x) = 255;
    }
  // Close the holes the sensor leaves in a moving hand (a few pixels at 640 px width).
  const int k = std::max(3, (w / 160) | 1);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  for (const auto& box : ignore) {
    std::vector<cv::Point> poly;
    for (const auto& c : box.Corners())
      poly.emplace_back(static_cast<int>(std::lround(c.x())), static_cast<int>(std::lround(c.y())));
    cv::fillConvexPoly(mask, poly, cv::Scalar(0));
  }
  Image<std::uint8_t> out(w, h, 1);
  std::copy(mask.datastart, mask.dataend, out.data());
  return out;
}

Image<float> NearerDepth(const RgbdFrame& frame, const std::vector<const StaticScene*>& models,
                         const ForegroundOptions& o) {
  Image<float> out(frame.depth_m.width(), frame.depth_m.height(), 1, 0.f);
  for (int y = 0; y < out.height(); ++y)
    for (int x = 0; x < out.width(); ++x) {
      const float z = frame.depth_m.at(x, y);
      if (!Valid(z)) continue;
      bool nearer = true;
      for (const StaticScene* m : models) {
        const float zb = m->depth_m.at(x, y);
        nearer = nearer &&
                 (zb <= 0 || z < zb - std::max(o.min_gap_m, o.noise_sigmas * m->sigma_m.at(x, y)));
      }
      if (nearer) out.at(x, y) = z;
    }
  return out;
}

ArmRegion FindArm(const Image<std::uint8_t>& mask_in, const Image<float>& depth_m,
                  const CameraIntrinsics& camera, const ForegroundOptions& o) {
  const int w = mask_in.width(), h = mask_in.height();
  ArmRegion arm;
  cv::Mat mask(h, w, CV_8U, const_cast<std::uint8_t*>(mask_in.data()));
  // Regions a few pixels apart are one (an arm just above a box's rim, a wrist behind a piece's
  // cleared box): components of the dilated mask, made of the mask's own pixels.
  cv::Mat joined;
  const int k = std::max(3, static_cast<int>(std::lround(o.join_fraction * w)) | 1);
  cv::dilate(mask, joined, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(joined, labels, stats, centroids, 8, CV_32S);
  std::vector<int> area(static_cast<std::size_t>(count), 0);
  std::vector<bool> touches(static_cast<std::size_t>(count), false);
  const auto at_edge = [&](int x, int y) {
    return x < o.border_px || y < o.border_px || x >= w - o.border_px || y >= h - o.border_px;
  };
  for (int y = 0; y < h; ++y) {
    const int* row = labels.ptr<int>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x)
      if (m[x]) {
        ++area[static_cast<std::size_t>(row[x])];
        if (at_edge(x, y)) touches[static_cast<std::size_t>(row[x])] = true;
      }
  }
  const int min_area =
      std::max(4, static_cast<int>(std::lround(o.min_area_fraction * static_cast<double>(w) * h)));
  int best = -1, best_area = 0;
  for (int l = 1; l < count; ++l) {
    const int pixels_in = area[static_cast<std::size_t>(l)];
    const bool border = touches[static_cast<std::size_t>(l)];
    if (border && pixels_in >= min_area && pixels_in > best_area) {
      best = l;
      best_area = pixels_in;
    }
  }
  if (best < 0) return arm;
  std::vector<Eigen::Vector2i> pixels;
  pixels.reserve(static_cast<std::size_t>(best_area));
  Eigen::Vector2d entry = Eigen::Vector2d::Zero();
  int at_border = 0;
  for (int y = 0; y < h; ++y) {
    const int* row = labels.ptr<int>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (row[x] != best || !m[x]) continue;
      pixels.emplace_back(x, y);
      if (at_edge(x, y)) {
        entry += Eigen::Vector2d(x, y);
        ++at_border;
      }
    }
  }
  arm.found = true;
  arm.area_px = best_area;
  arm.entry = entry / at_border;
  // The far end: the mean of the 1% of pixels farthest from the entry (at least 5).
  std::vector<double> dist(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i)
    dist[i] = (pixels[i].cast<double>() - arm.entry).norm();
  std::vector<double> sorted = dist;
  const std::size_t top = std::min(sorted.size(), std::max<std::size_t>(5, sorted.size() / 100));
  std::nth_element(sorted.begin(), sorted.end() - static_cast<long>(top), sorted.end());
  const double cut = *(sorted.end() - static_cast<long>(top));
  Eigen::Vector2d far = Eigen::Vector2d::Zero();
  int nfar = 0;
  for (std::size_t i = 0; i < pixels.size(); ++i)
    if (dist[i] >= cut) {
      far += pixels[i].cast<double>();
      ++nfar;
    }
  arm.far_end = far / nfar;
  // The depth there sets the hand's size in pixels.
  const auto depths_within = [&](const Eigen::Vector2d& c, double r) {
    std::vector<float> z;
    for (const auto& p : pixels)
      if ((p.cast<double>() - c).squaredNorm() <= r * r)
        if (const float v = depth_m.at(p.x(), p.y()); Valid(v)) z.push_back(v);
    return z;
  };
  std::vector<float> z_tip = depths_within(arm.far_end, 0.05 * w);
  if (z_tip.empty()) z_tip = depths_within(arm.far_end, 1e9);
  const double radius = z_tip.empty() ? 0.1 * w : camera.fx * o.hand_extent_m / Median(z_tip);
  std::vector<cv::Point2f> hand;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  std::vector<float> z_hand;
  for (const auto& p : pixels)
    if ((p.cast<double>() - arm.far_end).squaredNorm() <= radius * radius) {
      hand.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      centroid += p.cast<double>();
      if (const float v = depth_m.at(p.x(), p.y()); Valid(v)) z_hand.push_back(v);
    }
  arm.hand = centroid / static_cast<double>(hand.size());
  arm.hand_depth_m = z_hand.empty() ? std::numeric_limits<double>::quiet_NaN()
                                    : Median(z_hand) + o.hand_depth_offset_m;
  const cv::RotatedRect r = cv::minAreaRect(hand);
  arm.hand_box.center = arm.hand;
  arm.hand_box.width = std::max(1.0f, r.size.width);
  arm.hand_box.height = std::max(1.0f, r.size.height);
  arm.hand_box.angle_rad = r.angle * M_PI / 180.0;
  return arm;
}

ForegroundHandTrack TrackHandByForeground(int n, double fps, const RgbdOfFrame& frame_of,
                                          const CameraIntrinsics& camera,
                                          const ForegroundOptions& o,
                                          const BoxesOfFrame& piece_boxes,
                                          const std::string& what) {
  const int k = std::min(
      std::max(o.min_background_frames, static_cast<int>(std::lround(o.background_s * fps))),
      n / 4);
  if (k < o.min_background_frames)
    throw Error(fmt::format(
        "{}: {} frames are too few for the hand tracker (it needs {} hand-free frames at the "
        "start)",
        what, n, o.min_background_frames));
  const auto boxes = [&](int f) {
    return o.ignore_piece_boxes && piece_boxes ? piece_boxes(f) : std::vector<OrientedBox>{};
  };
  ForegroundHandTrack track;
  track.frames.resize(static_cast<std::size_t>(n));
  std::vector<RgbdFrame> start;
  for (int f = 0; f < k; ++f) start.push_back(frame_of(f));
  const StaticScene first = BuildStaticScene(start);
  const int w = first.depth_m.width(), h = first.depth_m.height();
  long long valid = 0;
  for (std::size_t i = 0; i < first.depth_m.size(); ++i) valid += first.depth_m.data()[i] > 0;
  if (valid < static_cast<long long>(w) * h / 10)
    throw Error(fmt::format(
        "{}: the first {} frames have depth in {:.1f}% of the pixels; the hand tracker needs the "
        "static scene's depth",
        what, k, 100.0 * static_cast<double>(valid) / (static_cast<double>(w) * h)));
  // Each frame of the start against the model: nothing may enter. A hand moving in them shows
  // against their median; one held still in all of them would not, and is the user's to avoid.
  for (int f = 0; f < k; ++f) {
    const ArmRegion a =
        FindArm(ForegroundMask(start[static_cast<std::size_t>(f)], {&first}, o, boxes(f)),
                start[static_cast<std::size_t>(f)].depth_m, camera, o);
    if (a.found)
      throw Error(fmt::format(
          "{}: frame {}: something enters the view during the first {} frames ({:.2f} s), which "
          "the hand tracker takes as the static scene; the recording must start without the "
          "hand in view (or give a hand model: --hand FILE.onnx)",
          what, f, k, k / fps));
  }
  track.start_background_frames = k;
  start.clear();
  // The end: the last frames where nothing enters, against the start's model.
  std::vector<RgbdFrame> end;
  for (int f = n - 1; f >= k && static_cast<int>(end.size()) < k; --f) {
    RgbdFrame fr = frame_of(f);
    if (FindArm(ForegroundMask(fr, {&first}, o, boxes(f)), fr.depth_m, camera, o).found) break;
    end.push_back(std::move(fr));
  }
  std::optional<StaticScene> last;
  if (static_cast<int>(end.size()) >= o.min_background_frames) {
    last = BuildStaticScene(end);
    track.end_background_frames = static_cast<int>(end.size());
    // The static scene of the end is that of the start but for the pieces moved: most pixels
    // agree, or the camera moved.
    long long both = 0, changed = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const float a = first.depth_m.at(x, y), b = last->depth_m.at(x, y);
        if (!(a > 0 && b > 0)) continue;
        ++both;
        const double margin = std::max(
            o.min_gap_m, o.noise_sigmas * std::max(first.sigma_m.at(x, y), last->sigma_m.at(x, y)));
        changed += std::abs(a - b) > margin;
      }
    if (both > 0 && changed > o.moved_camera_fraction * static_cast<double>(both))
      throw Error(fmt::format(
          "{}: the static scene at the end differs from the start in {:.0f}% of the pixels: "
          "the camera moved (the hand tracker needs a fixed camera)",
          what, 100.0 * static_cast<double>(changed) / static_cast<double>(both)));
  }
  end.clear();
  std::vector<const StaticScene*> models = {&first};
  if (last) models.push_back(&*last);
  for (int f = k; f < n; ++f) {
    const RgbdFrame fr = frame_of(f);
    const Image<std::uint8_t> mask = ForegroundMask(fr, models, o, boxes(f));
    long long fg = 0;
    for (std::size_t i = 0; i < mask.size(); ++i) fg += mask.data()[i] != 0;
    if (fg > static_cast<long long>(w) * h / 2)
      throw Error(fmt::format(
          "{}: frame {}: {:.0f}% of the image is nearer than the static scene: the camera moved "
          "or the view is blocked",
          what, f, 100.0 * static_cast<double>(fg) / (static_cast<double>(w) * h)));
    // What the start's static scene held and is now gone, entering from the border: an arm that
    // was in view from the first frame on (still there, it looked static).
    {
      Image<std::uint8_t> farther(w, h, 1, 0);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const float z = fr.depth_m.at(x, y), zb = first.depth_m.at(x, y);
          if (Valid(z) && zb > 0 &&
              z > zb + std::max(o.min_gap_m, o.noise_sigmas * first.sigma_m.at(x, y)))
            farther.at(x, y) = 255;
        }
      if (FindArm(farther, fr.depth_m, camera, o).found)
        throw Error(fmt::format(
            "{}: frame {}: something that was in view during the first {} frames ({:.2f} s) "
            "leaves it from the image border; the recording must start without the hand in view "
            "(or give a hand model: --hand FILE.onnx)",
            what, f, k, k / fps));
    }
    ArmRegion a = FindArm(mask, NearerDepth(fr, models, o), camera, o);
    if (a.found) {
      if (track.first_arm_frame < 0) track.first_arm_frame = f;
      track.last_arm_frame = f;
      ++track.arm_frames;
    }
    track.frames[static_cast<std::size_t>(f)] = a;
  }
  if (track.arm_frames == 0)
    throw Error(fmt::format(
        "{}: no arm ever enters the view: nothing nearer than the static scene of the first {} "
        "frames touches the image border",
        what, k));
  log::Debug(
      "foreground: static scene from {} frames at the start and {} at the end; arm in {} "
      "of {} frames ({}-{})",
      track.start_background_frames, track.end_background_frames, track.arm_frames, n,
      track.first_arm_frame, track.last_arm_frame);
  return track;
}

}  // namespace cad2skill::trajectory
