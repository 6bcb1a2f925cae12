#include "recording/realsense_bag.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <regex>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"
#include "core/parse.h"

namespace cad2skill::recording {
namespace fs = std::filesystem;
namespace {

struct Stream {
  int index = std::numeric_limits<int>::max();
  std::string prefix;  // "/device_0/sensor_1/Color_0"
  const BagConnection* image = nullptr;
  const BagConnection* info = nullptr;
  const BagConnection* tf = nullptr;
};

struct ParsedImage {
  std::uint64_t stamp_ns = 0;
  int width = 0, height = 0;
  std::string encoding;
  bool big_endian = false;
  std::uint32_t step = 0;
  std::size_t begin = 0, size = 0;  // pixel bytes in the message
};

void SkipHeader(RosReader& r, std::uint64_t* stamp_ns) {
  r.U32();  // seq
  const std::uint64_t sec = r.U32(), nsec = r.U32();
  if (stamp_ns) *stamp_ns = sec * 1000000000ull + nsec;
  r.String();  // frame_id
}

ParsedImage ParseImage(const std::vector<std::uint8_t>& data, const std::string& what) {
  RosReader r(data, what);
  ParsedImage im;
  SkipHeader(r, &im.stamp_ns);
  im.height = static_cast<int>(r.U32());
  im.width = static_cast<int>(r.U32());
  im.encoding = r.String();
  im.big_endian = r.U8() != 0;
  im.step = r.U32();
  std::tie(im.begin, im.size) = r.Bytes();
  if (static_cast<std::uint64_t>(im.step) * im.height > im.size)
    throw Error(fmt::format("{}: image of {} rows of {} bytes holds only {} bytes", what, im.height,
                            im.step, im.size));
  return im;
}

CameraIntrinsics ParseCameraInfo(const std::vector<std::uint8_t>& data, const std::string& what,
                                 std::array<double, 5>* coeffs) {
  RosReader r(data, what);
  SkipHeader(r, nullptr);
  CameraIntrinsics c;
  c.height = static_cast<int>(r.U32());
  c.width = static_cast<int>(r.U32());
  r.String();  // distortion model
  const std::uint32_t nd = r.U32();
  for (std::uint32_t i = 0; i < nd; ++i) {
    const double d = r.F64();
    if (coeffs && i < 5) (*coeffs)[i] = d;
  }
  double k[9];
  for (double& v : k) v = r.F64();
  c.fx = k[0];
  c.cx = k[2];
  c.fy = k[4];
  c.cy = k[5];
  if (!(c.fx > 0 && c.fy > 0 && c.width > 0 && c.height > 0))
    throw Error(fmt::format("{}: camera_info has no valid intrinsics (fx {}, fy {}, {}x{})", what,
                            c.fx, c.fy, c.width, c.height));
  return c;
}

Eigen::Isometry3d ParseTransform(const std::vector<std::uint8_t>& data, const std::string& what) {
  RosReader r(data, what);
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) t[i] = r.F64();
  double q[4];
  for (double& v : q) v = r.F64();  // x y z w
  Eigen::Quaterniond rot(q[3], q[0], q[1], q[2]);
  if (!(rot.norm() > 0.5))
    throw Error(fmt::format("{}: transform's rotation is not a unit quaternion", what));
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = rot.normalized().toRotationMatrix();
  out.translation() = t;
  return out;
}

bool SameCamera(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && std::abs(a.fx - b.fx) < 1e-6 &&
         std::abs(a.fy - b.fy) < 1e-6 && std::abs(a.cx - b.cx) < 1e-6 &&
         std::abs(a.cy - b.cy) < 1e-6;
}

}  // namespace

namespace {

// Pairs each colour frame with the depth frame nearest in time (within half the median colour
// frame step) into rec.frames and the bag's message lists; frames before both streams have
// started or after either has ended are left out, any other frame without a partner is an error.
void PairFrames(const fs::path& file, const std::vector<BagMessageRef>& cm,
                const std::vector<BagMessageRef>& dm, BagSource& bag, Recording& rec) {
  if (cm.size() < 2 || dm.empty())
    throw Error(
        fmt::format("{}: {} colour and {} depth frames", file.string(), cm.size(), dm.size()));
  std::vector<double> steps;
  for (std::size_t i = 1; i < cm.size(); ++i)
    steps.push_back(static_cast<double>(cm[i].time_ns - cm[i - 1].time_ns));
  std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2), steps.end());
  const double tolerance = 0.5 * steps[steps.size() / 2];
  // Frames before both streams have started or after either has ended are not an error.
  const std::uint64_t t0 = std::max(cm.front().time_ns, dm.front().time_ns);
  const std::uint64_t t1 = std::min(cm.back().time_ns, dm.back().time_ns);
  std::vector<bool> depth_used(dm.size(), false);
  std::vector<int> color_missing, depth_missing;
  for (std::size_t i = 0; i < cm.size(); ++i) {
    const std::uint64_t t = cm[i].time_ns;
    if (static_cast<double>(t) + tolerance < static_cast<double>(t0) ||
        static_cast<double>(t) > static_cast<double>(t1) + tolerance)
      continue;
    const auto it =
        std::lower_bound(dm.begin(), dm.end(), t,
                         [](const BagMessageRef& m, std::uint64_t v) { return m.time_ns < v; });
    std::size_t best = dm.size();
    double best_dt = tolerance;
    for (auto c : {it, it == dm.begin() ? it : it - 1}) {
      if (c == dm.end()) continue;
      const double dt = std::abs(static_cast<double>(c->time_ns) - static_cast<double>(t));
      if (dt <= best_dt) {
        best_dt = dt;
        best = static_cast<std::size_t>(c - dm.begin());
      }
    }
    if (best == dm.size() || depth_used[best]) {
      color_missing.push_back(static_cast<int>(i));
      continue;
    }
    depth_used[best] = true;
    const int index = static_cast<int>(bag.color.size());
    bag.color.push_back(cm[i]);
    bag.depth.push_back(dm[best]);
    rec.frames.push_back(
        {index, static_cast<double>(cm[i].time_ns - cm.front().time_ns) * 1e-9, {}, {}});
  }
  for (std::size_t j = 0; j < dm.size(); ++j) {
    const auto t = static_cast<double>(dm[j].time_ns);
    if (!depth_used[j] && t + tolerance >= static_cast<double>(t0) &&
        t <= static_cast<double>(t1) + tolerance)
      depth_missing.push_back(static_cast<int>(j));
  }
  if (!color_missing.empty() || !depth_missing.empty())
    throw Error(fmt::format(
        "{}: frames without a partner within {:.1f} ms: colour frames [{}] have no depth frame, "
        "depth frames [{}] no colour frame (indices in each stream)",
        file.string(), tolerance * 1e-6, ListIndices(color_missing), ListIndices(depth_missing)));
}

}  // namespace

Recording OpenBagRecording(const fs::path& file) {
  Recording rec;
  rec.dir = file;
  rec.bag = std::make_shared<BagSource>(file);
  BagSource& bag = *rec.bag;
  const std::regex stream_re(R"(^(/device_\d+/sensor_\d+/(Color|Depth)_(\d+))/(.+)$)");
  const std::regex units_re(R"(^/device_\d+/sensor_\d+/option/Depth Units/value$)");
  Stream color, depth;
  const BagConnection* units = nullptr;
  std::string topics;
  for (const BagConnection& c : bag.reader.connections()) {
    topics += (topics.empty() ? "" : ", ") + c.topic;
    std::smatch m;
    if (std::regex_match(c.topic, m, units_re)) units = &c;
    if (!std::regex_match(c.topic, m, stream_re)) continue;
    Stream& s = m[2] == "Color" ? color : depth;
    const int index = static_cast<int>(ParseInteger(m[3].str(), "topic " + c.topic, 0, 1 << 20));
    if (index > s.index) continue;
    if (index < s.index) s = Stream{index, m[1], nullptr, nullptr, nullptr};
    const std::string rest = m[4];
    if (rest == "image/data") s.image = &c;
    if (rest == "info/camera_info") s.info = &c;
    if (rest.rfind("tf/", 0) == 0) s.tf = &c;
  }
  for (const Stream* s : {&color, &depth})
    if (!s->image || !s->info)
      throw Error(fmt::format(
          "{}: no {} stream (a RealSense bag has /device_N/sensor_M/{}_K/image/data and "
          "info/camera_info); topics: {}",
          file.string(), s == &color ? "colour" : "depth", s == &color ? "Color" : "Depth",
          topics.empty() ? "none" : topics));
  const auto first = [&](const BagConnection* c) {
    const auto& m = bag.reader.messages(c->id);
    if (m.empty()) throw Error(fmt::format("{}: topic {} has no message", file.string(), c->topic));
    return bag.reader.Read(m.front());
  };
  rec.intrinsics.camera = ParseCameraInfo(
      first(color.info), file.string() + " " + color.info->topic, &rec.intrinsics.coeffs);
  bag.depth_camera =
      ParseCameraInfo(first(depth.info), file.string() + " " + depth.info->topic, nullptr);
  if (units) {
    const std::vector<std::uint8_t> data = first(units);
    RosReader r(data, file.string() + " " + units->topic);
    rec.intrinsics.depth_scale = r.F32();
    if (!(rec.intrinsics.depth_scale > 0))
      throw Error(fmt::format("{}: {} is {}, not a positive scale", file.string(), units->topic,
                              rec.intrinsics.depth_scale));
  } else {
    log::Warn("{}: no Depth Units option; depth taken as millimetres", file.string());
  }
  Eigen::Isometry3d ref_from_color = Eigen::Isometry3d::Identity(),
                    ref_from_depth = Eigen::Isometry3d::Identity();
  if (color.tf) ref_from_color = ParseTransform(first(color.tf), color.tf->topic);
  if (depth.tf) ref_from_depth = ParseTransform(first(depth.tf), depth.tf->topic);
  const Eigen::Isometry3d color_from_depth = ref_from_color.inverse() * ref_from_depth;
  const bool identity = color_from_depth.isApprox(Eigen::Isometry3d::Identity(), 1e-9);
  if (!identity || !SameCamera(bag.depth_camera, rec.intrinsics.camera)) {
    if (!color.tf && !depth.tf)
      throw Error(fmt::format(
          "{}: depth ({}x{}) and colour ({}x{}) have different intrinsics and the bag has no "
          "extrinsics ({}/tf/...) to register depth to colour",
          file.string(), bag.depth_camera.width, bag.depth_camera.height,
          rec.intrinsics.camera.width, rec.intrinsics.camera.height, color.prefix));
    bag.color_from_depth = color_from_depth;
  }

  // Pair colour frames with the depth frame nearest in time.
  PairFrames(file, bag.reader.messages(color.image->id), bag.reader.messages(depth.image->id), bag,
             rec);
  if (rec.frames.empty())
    throw Error(fmt::format("{}: colour and depth never overlap", file.string()));
  return rec;
}

namespace {

// One image message of the bag, parsed and checked against its stream's camera_info size.
ParsedImage ReadImageMessage(BagSource& bag, const BagMessageRef& message, const char* stream,
                             const CameraIntrinsics& camera, std::vector<std::uint8_t>* data,
                             std::string* what) {
  {
    std::lock_guard<std::mutex> lock(bag.mutex);
    *data = bag.reader.Read(message);
  }
  *what = fmt::format("{} {} frame at {:.3f} s", bag.reader.path().string(), stream,
                      static_cast<double>(message.time_ns) * 1e-9);
  const ParsedImage im = ParseImage(*data, *what);
  if (im.width != camera.width || im.height != camera.height)
    throw Error(fmt::format("{}: {}x{}, but the {} camera_info says {}x{}", *what, im.width,
                            im.height, stream, camera.width, camera.height));
  return im;
}

}  // namespace

Image<std::uint8_t> ReadBagColor(BagSource& bag, const BagMessageRef& message,
                                 const CameraIntrinsics& expected) {
  std::vector<std::uint8_t> data;
  std::string what;
  const ParsedImage im = ReadImageMessage(bag, message, "colour", expected, &data, &what);
  Image<std::uint8_t> out(im.width, im.height, 3);
  for (int y = 0; y < im.height; ++y) {
    const std::uint8_t* row = data.data() + im.begin + static_cast<std::size_t>(y) * im.step;
    for (int x = 0; x < im.width; ++x) {
      std::uint8_t rgb[3];
      if (im.encoding == "rgb8" || im.encoding == "bgr8") {
        std::memcpy(rgb, row + 3 * x, 3);
        if (im.encoding == "bgr8") std::swap(rgb[0], rgb[2]);
      } else if (im.encoding == "rgba8" || im.encoding == "bgra8") {
        std::memcpy(rgb, row + 4 * x, 3);
        if (im.encoding == "bgra8") std::swap(rgb[0], rgb[2]);
      } else if (im.encoding == "mono8") {
        rgb[0] = rgb[1] = rgb[2] = row[x];
      } else if (im.encoding == "yuv422_yuy2" || im.encoding == "yuyv" || im.encoding == "yuv422") {
        const std::uint8_t* p = row + 4 * (x / 2);  // Y0 U Y1 V
        const double yy = p[x % 2 == 0 ? 0 : 2], u = p[1] - 128.0, v = p[3] - 128.0;
        const double c[3] = {yy + 1.402 * v, yy - 0.344136 * u - 0.714136 * v, yy + 1.772 * u};
        for (int k = 0; k < 3; ++k)
          rgb[k] = static_cast<std::uint8_t>(std::clamp(std::lround(c[k]), 0L, 255L));
      } else {
        throw Error(
            fmt::format("{}: colour encoding '{}' is not read (rgb8, bgr8, rgba8, bgra8, "
                        "mono8, yuyv)",
                        what, im.encoding));
      }
      for (int k = 0; k < 3; ++k) out.at(x, y, k) = rgb[k];
    }
  }
  return out;
}

Image<std::uint16_t> ReadBagDepth(BagSource& bag, const BagMessageRef& message,
                                  const StreamIntrinsics& color) {
  const CameraIntrinsics& dc = bag.depth_camera;
  std::vector<std::uint8_t> data;
  std::string what;
  const ParsedImage im = ReadImageMessage(bag, message, "depth", dc, &data, &what);
  if (im.encoding != "16UC1" && im.encoding != "mono16")
    throw Error(
        fmt::format("{}: depth encoding '{}' (16UC1 or mono16 expected)", what, im.encoding));
  Image<std::uint16_t> depth(im.width, im.height, 1);
  for (int y = 0; y < im.height; ++y) {
    const std::uint8_t* row = data.data() + im.begin + static_cast<std::size_t>(y) * im.step;
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = row + 2 * x;
      depth.at(x, y) = im.big_endian ? static_cast<std::uint16_t>(p[0] << 8 | p[1])
                                     : static_cast<std::uint16_t>(p[1] << 8 | p[0]);
    }
  }
  if (!bag.color_from_depth) return depth;
  return AlignDepthToColor(depth, dc, color.camera, *bag.color_from_depth, color.depth_scale);
}

Image<std::uint16_t> AlignDepthToColor(const Image<std::uint16_t>& depth,
                                       const CameraIntrinsics& depth_camera,
                                       const CameraIntrinsics& color_camera,
                                       const Eigen::Isometry3d& color_from_depth,
                                       double depth_scale) {
  Image<std::uint16_t> out(color_camera.width, color_camera.height, 1, 0);
  for (int y = 0; y < depth.height(); ++y) {
    for (int x = 0; x < depth.width(); ++x) {
      const std::uint16_t d = depth.at(x, y);
      if (d == 0) continue;
      const double z = d * depth_scale;
      const Eigen::Vector3d centre = color_from_depth * depth_camera.Unproject(x, y, z);
      if (!(centre.z() > 0)) continue;
      const double value = std::round(centre.z() / depth_scale);
      if (value < 1 || value > 65535) continue;
      const auto zc = static_cast<std::uint16_t>(value);
      const auto a =
          color_camera.Project(color_from_depth * depth_camera.Unproject(x - 0.5, y - 0.5, z));
      const auto b =
          color_camera.Project(color_from_depth * depth_camera.Unproject(x + 0.5, y + 0.5, z));
      if (!a || !b) continue;
      int x0 = static_cast<int>(std::ceil(std::min(a->x(), b->x())));
      int x1 = static_cast<int>(std::floor(std::max(a->x(), b->x())));
      int y0 = static_cast<int>(std::ceil(std::min(a->y(), b->y())));
      int y1 = static_cast<int>(std::floor(std::max(a->y(), b->y())));
      if (x0 > x1) x0 = x1 = static_cast<int>(std::lround(0.5 * (a->x() + b->x())));
      if (y0 > y1) y0 = y1 = static_cast<int>(std::lround(0.5 * (a->y() + b->y())));
      for (int v = std::max(y0, 0); v <= std::min(y1, out.height() - 1); ++v)
        for (int u = std::max(x0, 0); u <= std::min(x1, out.width() - 1); ++u) {
          std::uint16_t& o = out.at(u, v);
          if (o == 0 || zc < o) o = zc;
        }
    }
  }
  return out;
}

void WriteRealSenseBag(const Recording& rec, const fs::path& file, BagCompression compression) {
  BagWriter w(file, compression);
  const auto depth = w.AddConnection("/device_0/sensor_0/Depth_0/image/data", "sensor_msgs/Image");
  const auto depth_info =
      w.AddConnection("/device_0/sensor_0/Depth_0/info/camera_info", "sensor_msgs/CameraInfo");
  const auto color = w.AddConnection("/device_0/sensor_1/Color_0/image/data", "sensor_msgs/Image");
  const auto color_info =
      w.AddConnection("/device_0/sensor_1/Color_0/info/camera_info", "sensor_msgs/CameraInfo");
  const auto units =
      w.AddConnection("/device_0/sensor_0/option/Depth Units/value", "std_msgs/Float32");
  const CameraIntrinsics& c = rec.intrinsics.camera;
  w.Write(depth_info, 0, CameraInfoMessage(c, {0, 0, 0, 0, 0}));
  w.Write(color_info, 0, CameraInfoMessage(c, rec.intrinsics.coeffs));
  w.Write(units, 0, Float32Message(static_cast<float>(rec.intrinsics.depth_scale)));
  for (const FrameFiles& f : rec.frames) {
    const auto t = static_cast<std::uint64_t>(std::llround(f.timestamp_s * 1e9)) + 1000000000ull;
    const Image<std::uint8_t> rgb = ReadColor(rec, f);
    const Image<std::uint16_t> d = ReadDepthRaw(rec, f);
    w.Write(color, t, ImageMessage(t, "rgb8", c.width, c.height, 3, rgb.data()));
    w.Write(depth, t, ImageMessage(t, "16UC1", c.width, c.height, 2, d.data()));
  }
  w.Close();
}

std::vector<std::uint8_t> ImageMessage(std::uint64_t stamp_ns, const std::string& encoding,
                                       int width, int height, int bytes_per_pixel,
                                       const void* pixels) {
  RosWriter w;
  w.U32(0);
  w.U32(static_cast<std::uint32_t>(stamp_ns / 1000000000ull));
  w.U32(static_cast<std::uint32_t>(stamp_ns % 1000000000ull));
  w.String("");
  w.U32(static_cast<std::uint32_t>(height));
  w.U32(static_cast<std::uint32_t>(width));
  w.String(encoding);
  w.U8(0);
  w.U32(static_cast<std::uint32_t>(width * bytes_per_pixel));
  w.Bytes(static_cast<const std::uint8_t*>(pixels),
          static_cast<std::size_t>(width) * height * bytes_per_pixel);
  return w.data;
}

std::vector<std::uint8_t> CameraInfoMessage(const CameraIntrinsics& c,
                                            const std::array<double, 5>& coeffs) {
  RosWriter w;
  w.U32(0);
  w.U32(0);
  w.U32(0);
  w.String("");
  w.U32(static_cast<std::uint32_t>(c.height));
  w.U32(static_cast<std::uint32_t>(c.width));
  w.String("Brown Conrady");
  w.U32(5);
  for (double d : coeffs) w.F64(d);
  for (double k : {c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0}) w.F64(k);
  for (double r : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) w.F64(r);
  for (double p : {c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0}) w.F64(p);
  for (int i = 0; i < 6; ++i) w.U32(0);  // binning, roi
  w.U8(0);
  return w.data;
}

std::vector<std::uint8_t> TransformMessage(const Eigen::Isometry3d& t) {
  RosWriter w;
  for (int i = 0; i < 3; ++i) w.F64(t.translation()[i]);
  const Eigen::Quaterniond q(t.linear());
  for (double v : {q.x(), q.y(), q.z(), q.w()}) w.F64(v);
  return w.data;
}

std::vector<std::uint8_t> Float32Message(float value) {
  RosWriter w;
  w.F32(value);
  return w.data;
}

}  // namespace cad2skill::recording
