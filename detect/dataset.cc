#include "detect/dataset.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/config.h"
#include "core/error.h"

namespace cad2skill::detect {
namespace fs = std::filesystem;
namespace {

// Ultralytics' img2label_paths: the last /images/ becomes /labels/, the extension .txt.
fs::path LabelPathFor(const fs::path& image) {
  const std::string s = image.string();
  const std::string key = "/images/";
  const auto pos = s.rfind(key);
  fs::path label = pos == std::string::npos
                       ? image.parent_path() / image.filename()
                       : fs::path(s.substr(0, pos) + "/labels/" + s.substr(pos + key.size()));
  label.replace_extension(".txt");
  return label;
}

void AddSource(const fs::path& base, const std::string& entry, const fs::path& yaml,
               std::vector<fs::path>& images) {
  fs::path p = entry;
  if (p.is_relative()) p = base / p;
  if (fs::is_directory(p)) {
    const auto list = ListImages(p);
    images.insert(images.end(), list.begin(), list.end());
  } else if (fs::is_regular_file(p) && p.extension() == ".txt") {
    std::ifstream in(p);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      fs::path img = line;
      if (img.is_relative()) img = p.parent_path() / img;
      images.push_back(img.lexically_normal());
    }
  } else {
    throw Error(yaml.string() + ": split source '" + entry + "' (" + p.string() +
                ") is neither a folder of images nor a .txt list");
  }
}

std::vector<double> ParseLine(const std::string& line, const fs::path& path, int line_no,
                              std::size_t min_fields, std::size_t max_fields) {
  std::istringstream in(line);
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(tok, &used));
      if (used != tok.size()) throw std::invalid_argument(tok);
    } catch (const std::exception&) {
      throw Error(path.string() + ":" + std::to_string(line_no) + ": not a number: '" + tok + "'");
    }
    if (!std::isfinite(v.back()))
      throw Error(path.string() + ":" + std::to_string(line_no) + ": non-finite value '" + tok +
                  "'");
  }
  if (v.size() < min_fields || v.size() > max_fields)
    throw Error(path.string() + ":" + std::to_string(line_no) + ": expected " +
                std::to_string(min_fields) +
                (max_fields != min_fields ? " or " + std::to_string(max_fields) : std::string()) +
                " fields (class x1 y1 ... x4 y4" + (max_fields > 9 ? " conf" : "") + "), got " +
                std::to_string(v.size()));
  const double c = v[0];
  if (c != std::floor(c) || c < 0)
    throw Error(path.string() + ":" + std::to_string(line_no) + ": class '" + std::to_string(c) +
                "' is not a non-negative integer");
  return v;
}

template <typename Fn>
void ForEachLine(const fs::path& path, Fn fn) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read " + path.string());
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    fn(line, no);
  }
}

}  // namespace

bool IsImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff" || ext == ".webp";
}

std::vector<fs::path> ListImages(const fs::path& folder) {
  std::vector<fs::path> out;
  if (!fs::is_directory(folder)) throw Error("image folder not found: " + folder.string());
  for (const auto& e : fs::recursive_directory_iterator(folder))
    if (e.is_regular_file() && IsImageFile(e.path())) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

LabelledSet DataYamlFromRoot(const YAML::Node& root, const fs::path& yaml,
                             const std::string& split) {
  if (!root.IsMap()) throw Error(yaml.string() + ": expected a mapping with names and splits");
  fs::path base = yaml.parent_path();
  if (root["path"] && root["path"].IsScalar()) {
    fs::path p = root["path"].as<std::string>();
    base = p.is_relative() ? base / p : p;
  }
  LabelledSet set;
  const YAML::Node names = root["names"];
  if (!names) throw Error(yaml.string() + ": missing key 'names'");
  if (names.IsSequence()) {
    for (const auto& n : names) set.names.push_back(n.as<std::string>());
  } else if (names.IsMap()) {
    std::vector<std::pair<int, std::string>> items;
    for (const auto& kv : names)
      items.emplace_back(kv.first.as<int>(), kv.second.as<std::string>());
    std::sort(items.begin(), items.end());
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (items[i].first != static_cast<int>(i))
        throw Error(yaml.string() + ": names: class ids must be 0.." +
                    std::to_string(items.size() - 1) + ", found " + std::to_string(items[i].first));
      set.names.push_back(items[i].second);
    }
  } else {
    throw Error(yaml.string() + ": 'names' must be a list or a map of id: name");
  }
  if (split.empty()) return set;  // names only
  const YAML::Node source = root[split];
  if (!source) {
    std::string keys;
    for (const auto& kv : root) keys += (keys.empty() ? "" : ", ") + kv.first.as<std::string>();
    throw Error(yaml.string() + ": no split '" + split + "' (keys: " + keys + ")");
  }
  std::vector<fs::path> images;
  if (source.IsSequence()) {
    for (const auto& s : source) AddSource(base, s.as<std::string>(), yaml, images);
  } else {
    AddSource(base, source.as<std::string>(), yaml, images);
  }
  for (const auto& img : images) set.images.push_back({img, LabelPathFor(img)});
  return set;
}

}  // namespace

LabelledSet ReadDataYaml(const fs::path& yaml, const std::string& split) {
  if (!fs::exists(yaml)) throw Error("data file not found: " + yaml.string());
  std::error_code ec;
  if (const auto bytes = fs::file_size(yaml, ec); !ec && bytes > kMaxYamlBytes) {
    throw Error(fmt::format("{}: {} bytes; a data.yaml is at most {} bytes", yaml.string(), bytes,
                            kMaxYamlBytes));
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml.string());
  } catch (const YAML::Exception& e) {
    throw Error(yaml.string() + ":" + std::to_string(e.mark.line + 1) + ": invalid YAML: " + e.msg);
  }
  // yaml-cpp's conversions throw "bad conversion" with only a position: name the file and say
  // what was expected.
  try {
    return DataYamlFromRoot(root, yaml, split);
  } catch (const YAML::Exception& e) {
    throw Error(fmt::format(
        "{}:{}:{}: {} (a value of the wrong type: names are a list or 'ID: name' with whole-number "
        "IDs, path and splits are paths)",
        yaml.string(), e.mark.line + 1, e.mark.column + 1, e.msg));
  }
}

LabelledSet ReadImageFolder(const fs::path& images, const fs::path& labels) {
  LabelledSet set;
  for (const auto& img : ListImages(images)) {
    fs::path rel = fs::relative(img, images);
    rel.replace_extension(".txt");
    set.images.push_back({img, labels / rel});
  }
  return set;
}

OrientedBox BoxFromCorners(const std::array<Eigen::Vector2d, 4>& corners) {
  std::vector<cv::Point2f> pts;
  for (const auto& c : corners)
    pts.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  const cv::RotatedRect r = cv::minAreaRect(pts);
  OrientedBox b;
  b.center = {r.center.x, r.center.y};
  b.width = r.size.width;
  b.height = r.size.height;
  b.angle_rad = r.angle / 180.0 * std::numbers::pi;
  return b;
}

namespace {

std::array<Eigen::Vector2d, 4> Corners(const std::vector<double>& v, int width, int height) {
  std::array<Eigen::Vector2d, 4> corners;
  for (int k = 0; k < 4; ++k)
    corners[static_cast<std::size_t>(k)] = {v[static_cast<std::size_t>(1 + 2 * k)] * width,
                                            v[static_cast<std::size_t>(2 + 2 * k)] * height};
  return corners;
}

void CheckClass(double c, int num_classes, const fs::path& path, int no) {
  if (num_classes > 0 && c >= num_classes)
    throw Error(path.string() + ":" + std::to_string(no) + ": class " +
                std::to_string(static_cast<int>(c)) + " is not one of the " +
                std::to_string(num_classes) + " names");
}

}  // namespace

std::vector<LabelCorners> ReadObbCorners(const fs::path& path, int num_classes) {
  std::vector<LabelCorners> out;
  if (!fs::exists(path)) return out;  // an image without objects
  ForEachLine(path, [&](const std::string& line, int no) {
    const auto v = ParseLine(line, path, no, 9, 9);
    CheckClass(v[0], num_classes, path, no);
    // Normalised corners. A rotated box near the border can have a corner a little outside the
    // image, but one outside [-1, 2] is no corner of a box that overlaps the image (1e30 was
    // scored).
    for (std::size_t k = 1; k < 9; ++k)
      if (v[k] < -1 || v[k] > 2)
        throw Error(fmt::format(
            "{}:{}: corner coordinate {} is not normalised (outside [-1, 2] of the image size)",
            path.string(), no, v[k]));
    out.push_back({Corners(v, 1, 1), static_cast<int>(v[0])});
  });
  return out;
}

std::vector<LabelBox> ReadObbLabels(const fs::path& path, int width, int height, int num_classes) {
  std::vector<LabelBox> out;
  for (auto& l : ReadObbCorners(path, num_classes)) {
    for (auto& p : l.corners) p = {p.x() * width, p.y() * height};
    out.push_back({BoxFromCorners(l.corners), l.class_id});
  }
  return out;
}

std::vector<Detection> ReadObbPredictions(const fs::path& path, int width, int height,
                                          int num_classes, bool confidence_optional) {
  std::vector<Detection> out;
  if (!fs::exists(path)) return out;
  ForEachLine(path, [&](const std::string& line, int no) {
    const auto v = ParseLine(line, path, no, confidence_optional ? 9 : 10, 10);
    CheckClass(v[0], num_classes, path, no);
    Detection d;
    d.box = BoxFromCorners(Corners(v, width, height));
    d.class_id = static_cast<int>(v[0]);
    d.confidence = v.size() == 10 ? static_cast<float>(v[9]) : 1.0f;
    out.push_back(d);
  });
  return out;
}

}  // namespace cad2skill::detect
