#include "train_export/bop.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "train_export/bop_json.h"

namespace cad2skill::train_export::bop {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {

nlohmann::json RowMajor(const Eigen::Matrix3d& r) {
  nlohmann::json j = nlohmann::json::array();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) j.push_back(r(a, b));
  return j;
}

nlohmann::json Millimetres(const Eigen::Vector3d& t) {
  return {1000 * t.x(), 1000 * t.y(), 1000 * t.z()};
}

// `count` finite numbers under `key`.
std::vector<double> Numbers(const ordered_json& j, const char* key, std::size_t count,
                            const fs::path& file) {
  if (!j.is_object() || !j.contains(key))
    throw Error(fmt::format("{}: missing key '{}'", file.string(), key));
  const auto& v = j.at(key);
  std::vector<double> out;
  if (v.is_array() && v.size() == count)
    for (const auto& x : v)
      if (x.is_number() && std::isfinite(x.get<double>())) out.push_back(x.get<double>());
  if (out.size() != count)
    throw Error(fmt::format("{}: key '{}': expected {} finite numbers, got {}", file.string(), key,
                            count, v.dump()));
  return out;
}

}  // namespace

std::string Id(int index) { return fmt::format("{:06d}", index); }

std::string MaskName(int view, int instance) {
  return fmt::format("{}_{}.png", Id(view), Id(instance));
}

std::array<int, 4> MaskBox(const Image<std::uint8_t>& mask) {
  const int w = mask.width(), h = mask.height();
  int x0 = w, y0 = h, x1 = -1, y1 = -1;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (mask.at(x, y) == 0) continue;
      x0 = std::min(x0, x);
      y0 = std::min(y0, y);
      x1 = std::max(x1, x);
      y1 = std::max(y1, y);
    }
  }
  if (x1 < 0) return {-1, -1, -1, -1};
  return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

SceneFiles SceneJson(const std::vector<View>& views) {
  ordered_json cameras, gts, infos;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const View& view = views[v];
    const CameraIntrinsics& k = view.intrinsics;
    ordered_json gt = ordered_json::array();
    ordered_json info = ordered_json::array();
    for (const Instance& inst : view.instances) {
      gt.push_back({{"cam_R_m2c", RowMajor(inst.camera_from_object.linear())},
                    {"cam_t_m2c", Millimetres(inst.camera_from_object.translation())},
                    {"obj_id", inst.obj_id},
                    {"instance_id", inst.instance_id}});
      ordered_json entry;
      entry["bbox_visib"] = inst.bbox_visib;
      entry["px_count_visib"] = inst.px_count_visib;
      if (inst.amodal) {
        entry["bbox_obj"] = inst.bbox_obj;
        entry["px_count_all"] = inst.px_count_all;
        entry["px_count_valid"] = inst.px_count_all;
        entry["visib_fract"] = inst.px_count_all > 0
                                   ? static_cast<double>(inst.px_count_visib) / inst.px_count_all
                                   : 0.0;
      }
      info.push_back(entry);
    }
    const std::string key = std::to_string(v);
    cameras[key] = {{"cam_K", {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0}},
                    {"cam_R_w2c", RowMajor(view.camera_from_world.linear())},
                    {"cam_t_w2c", Millimetres(view.camera_from_world.translation())},
                    {"depth_scale", view.depth_scale_mm},
                    {"width", k.width},
                    {"height", k.height}};
    gts[key] = gt;
    infos[key] = info;
  }
  return {cameras.dump(2) + "\n", gts.dump(2) + "\n", infos.dump(2) + "\n"};
}

CameraIntrinsics ReadIntrinsics(const ordered_json& camera, const fs::path& file) {
  const std::vector<double> k = Numbers(camera, "cam_K", 9, file);
  CameraIntrinsics c;
  c.width = c.height = 0;
  c.fx = k[0];
  c.cx = k[2];
  c.fy = k[4];
  c.cy = k[5];
  return c;
}

Pose ReadCameraFromObject(const ordered_json& gt, const fs::path& file) {
  const std::vector<double> r = Numbers(gt, "cam_R_m2c", 9, file);
  const std::vector<double> t = Numbers(gt, "cam_t_m2c", 3, file);
  Pose pose = Pose::Identity();
  for (int i = 0; i < 9; ++i) pose.linear()(i / 3, i % 3) = r[static_cast<std::size_t>(i)];
  pose.translation() = Eigen::Vector3d(t[0] / 1000, t[1] / 1000, t[2] / 1000);
  return pose;
}

}  // namespace cad2skill::train_export::bop
