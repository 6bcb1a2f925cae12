#include "recording/recording.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/image_check.h"
#include "core/io.h"
#include "core/parse.h"
#include "recording/realsense_bag.h"

namespace cad2skill::recording {
namespace fs = std::filesystem;

std::string FrameName(int index) { return fmt::format("{:06d}", index); }

std::string IntrinsicsToJson(const StreamIntrinsics& in) {
  nlohmann::ordered_json j;
  j["width"] = in.camera.width;
  j["height"] = in.camera.height;
  j["fx"] = in.camera.fx;
  j["fy"] = in.camera.fy;
  j["ppx"] = in.camera.cx;
  j["ppy"] = in.camera.cy;
  j["model"] = in.model;
  j["coeffs"] = in.coeffs;
  j["depth_scale"] = in.depth_scale;
  return j.dump(2) + "\n";
}

StreamIntrinsics ReadStreamIntrinsics(const fs::path& file) {
  StreamIntrinsics out;
  out.camera = ReadIntrinsicsJson(file);  // width, height, fx, fy, ppx, ppy (checked there)
  nlohmann::json j = nlohmann::json::parse(ReadFile(file));
  if (!j.contains("depth_scale"))
    throw Error(
        fmt::format("{}: missing key 'depth_scale' (metres per depth unit)", file.string()));
  if (!j["depth_scale"].is_number() || !(j["depth_scale"].get<double>() > 0))
    throw Error(fmt::format("{}: 'depth_scale' must be a positive number, got {}", file.string(),
                            j["depth_scale"].dump()));
  out.depth_scale = j["depth_scale"].get<double>();
  if (j.contains("model")) {
    if (!j["model"].is_string())
      throw Error(fmt::format("{}: 'model' must be a string", file.string()));
    out.model = j["model"].get<std::string>();
  }
  if (j.contains("coeffs")) {
    const auto& c = j["coeffs"];
    if (!c.is_array() || c.size() != 5 ||
        !std::all_of(c.begin(), c.end(), [](const auto& v) { return v.is_number(); }))
      throw Error(fmt::format("{}: 'coeffs' must be 5 numbers, got {}", file.string(), c.dump()));
    for (std::size_t i = 0; i < 5; ++i) out.coeffs[i] = c[i].get<double>();
  }
  return out;
}

double Recording::fps() const {
  if (frames.size() < 2) return 0;
  std::vector<double> steps;
  for (std::size_t i = 1; i < frames.size(); ++i)
    steps.push_back(frames[i].timestamp_s - frames[i - 1].timestamp_s);
  std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2), steps.end());
  return 1.0 / steps[steps.size() / 2];
}

namespace {

// Frame index -> file of a folder, for names that are integers followed by the extensions.
std::map<int, fs::path> ListFrames(const fs::path& dir, const std::set<std::string>& exts) {
  if (!fs::is_directory(dir)) throw Error(fmt::format("{}: no such folder", dir.string()));
  std::map<int, fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || !exts.contains(e.path().extension().string())) continue;
    const std::string stem = e.path().stem().string();
    if (stem.empty() || !std::all_of(stem.begin(), stem.end(), ::isdigit)) continue;
    out[static_cast<int>(ParseInteger(stem, e.path().string() + ": frame number", 0,
                                      std::numeric_limits<int>::max()))] = e.path();
  }
  return out;
}

}  // namespace

std::string ListIndices(const std::vector<int>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size() && i < 10; ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  if (v.size() > 10) s += fmt::format(", ... ({} in all)", v.size());
  return s;
}

struct VideoReader {
  cv::VideoCapture capture;
  int next = 0;  // index of the frame the next read() returns
};

Recording OpenRecording(const fs::path& dir) {
  if (dir.extension() == ".bag") {
    if (!fs::is_regular_file(dir)) throw Error(fmt::format("{}: no such bag file", dir.string()));
    return OpenBagRecording(dir);
  }
  Recording rec;
  rec.dir = dir;
  if (!fs::is_directory(dir))
    throw Error(fmt::format("{}: no such recording folder", dir.string()));
  rec.intrinsics = ReadStreamIntrinsics(dir / "intrinsics.json");
  if (!fs::is_directory(dir / "color")) {
    for (const char* ext : {".mp4", ".avi", ".mkv", ".mov"})
      if (fs::exists(dir / (std::string("color") + ext)))
        rec.color_video = dir / (std::string("color") + ext);
    if (rec.color_video.empty())
      throw Error(fmt::format("{}: neither a color/ folder nor a color.mp4/.avi/.mkv/.mov video",
                              dir.string()));
  }
  std::map<int, fs::path> color;
  double video_fps = 0;
  if (!rec.color_video.empty()) {
    rec.video = std::make_shared<VideoReader>();
    if (!rec.video->capture.open(rec.color_video.string()))
      throw Error(fmt::format("{}: cannot be opened as a video", rec.color_video.string()));
    video_fps = rec.video->capture.get(cv::CAP_PROP_FPS);
    // Count by decoding: container frame counts are not reliable.
    int count = 0;
    while (rec.video->capture.grab()) ++count;
    if (count == 0)
      throw Error(fmt::format("{}: no frames can be decoded", rec.color_video.string()));
    for (int i = 0; i < count; ++i) color[i] = fs::path();
    rec.video->capture.open(rec.color_video.string());
    rec.video->next = 0;
  } else {
    color = ListFrames(dir / "color", {".png", ".jpg"});
  }
  const auto depth = ListFrames(dir / "depth", {".png"});
  if (color.empty()) throw Error(fmt::format("{}: no colour frames", (dir / "color").string()));
  std::vector<int> no_depth, no_color;
  for (const auto& [i, f] : color)
    if (!depth.contains(i)) no_depth.push_back(i);
  for (const auto& [i, f] : depth)
    if (!color.contains(i)) no_color.push_back(i);
  if (!no_depth.empty() || !no_color.empty())
    throw Error(
        fmt::format("{}: {} colour{} and {} depth frames; frames without depth: [{}]; "
                    "frames without colour: [{}]",
                    dir.string(), color.size(),
                    rec.color_video.empty() ? "" : " (" + rec.color_video.filename().string() + ")",
                    depth.size(), ListIndices(no_depth), ListIndices(no_color)));
  std::vector<int> gaps;
  int expected = 0;
  for (const auto& [i, f] : color) {
    for (; expected < i; ++expected) gaps.push_back(expected);
    expected = i + 1;
  }
  if (!gaps.empty())
    throw Error(
        fmt::format("{}: frames missing from the sequence: [{}]", dir.string(), ListIndices(gaps)));
  // timestamps.csv: frame,timestamp_s
  const fs::path ts_file = dir / "timestamps.csv";
  if (!rec.color_video.empty() && !fs::exists(ts_file)) {
    if (!(video_fps > 0))
      throw Error(fmt::format("{}: no timestamps.csv and the video has no frame rate",
                              rec.color_video.string()));
    for (const auto& [i, f] : color) rec.frames.push_back({i, i / video_fps, f, depth.at(i)});
    return rec;
  }
  std::istringstream in(ReadFile(ts_file));
  std::string line;
  std::map<int, double> stamps;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || (line_no == 1 && line.rfind("frame", 0) == 0)) continue;
    int index = -1;
    double t = 0;
    char comma = 0;
    std::istringstream ls(line);
    if (!(ls >> index >> comma >> t) || comma != ',' || !std::isfinite(t))
      throw Error(fmt::format("{}:{}: expected 'frame,timestamp_s', got '{}'", ts_file.string(),
                              line_no, line));
    stamps[index] = t;
  }
  std::vector<int> no_stamp;
  for (const auto& [i, f] : color) {
    auto it = stamps.find(i);
    if (it == stamps.end()) {
      no_stamp.push_back(i);
      continue;
    }
    rec.frames.push_back({i, it->second, f, depth.at(i)});
  }
  if (!no_stamp.empty())
    throw Error(fmt::format("{}: frames without a timestamp: [{}]", ts_file.string(),
                            ListIndices(no_stamp)));
  for (std::size_t k = 1; k < rec.frames.size(); ++k)
    if (!(rec.frames[k].timestamp_s > rec.frames[k - 1].timestamp_s))
      throw Error(fmt::format("{}: timestamps do not increase at frame {} ({} after {})",
                              ts_file.string(), rec.frames[k].index, rec.frames[k].timestamp_s,
                              rec.frames[k - 1].timestamp_s));
  return rec;
}

namespace {

void CheckSize(const cv::Mat& m, const Recording& rec, const fs::path& file) {
  if (m.empty()) throw Error(fmt::format("{}: cannot be decoded as an image", file.string()));
  const auto& c = rec.intrinsics.camera;
  if (m.cols != c.width || m.rows != c.height)
    throw Error(fmt::format("{}: {}x{}, but intrinsics.json says {}x{}", file.string(), m.cols,
                            m.rows, c.width, c.height));
}

}  // namespace

Image<std::uint8_t> ReadColor(const Recording& rec, const FrameFiles& frame) {
  if (rec.bag)
    return ReadBagColor(*rec.bag, rec.bag->color.at(static_cast<std::size_t>(frame.index)),
                        rec.intrinsics.camera);
  cv::Mat bgr;
  if (rec.video) {
    VideoReader& v = *rec.video;
    if (v.next != frame.index) {
      v.capture.set(cv::CAP_PROP_POS_FRAMES, frame.index);
      v.next = frame.index;
    }
    if (!v.capture.read(bgr))
      throw Error(
          fmt::format("{}: frame {} cannot be decoded", rec.color_video.string(), frame.index));
    ++v.next;
    CheckSize(bgr, rec, rec.color_video);
  } else {
    CheckImageFile(frame.color);
    bgr = cv::imread(frame.color.string(), cv::IMREAD_COLOR);
    CheckSize(bgr, rec, frame.color);
  }
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  Image<std::uint8_t> out(rgb.cols, rgb.rows, 3);
  for (int y = 0; y < rgb.rows; ++y)
    std::copy_n(rgb.ptr<std::uint8_t>(y), rgb.cols * 3, &out.at(0, y, 0));
  return out;
}

Image<std::uint16_t> ReadDepthRaw(const Recording& rec, const FrameFiles& frame) {
  if (rec.bag)
    return ReadBagDepth(*rec.bag, rec.bag->depth.at(static_cast<std::size_t>(frame.index)),
                        rec.intrinsics);
  CheckImageFile(frame.depth);
  cv::Mat d = cv::imread(frame.depth.string(), cv::IMREAD_ANYDEPTH);
  CheckSize(d, rec, frame.depth);
  if (d.type() != CV_16UC1)
    throw Error(fmt::format("{}: depth must be a 16-bit single-channel PNG", frame.depth.string()));
  Image<std::uint16_t> out(d.cols, d.rows, 1);
  for (int y = 0; y < d.rows; ++y) std::copy_n(d.ptr<std::uint16_t>(y), d.cols, &out.at(0, y, 0));
  return out;
}

Image<float> ReadDepthMetres(const Recording& rec, const FrameFiles& frame) {
  const Image<std::uint16_t> raw = ReadDepthRaw(rec, frame);
  Image<float> out(raw.width(), raw.height(), 1);
  const auto scale = static_cast<float>(rec.intrinsics.depth_scale);
  for (std::size_t i = 0; i < raw.size(); ++i) out.data()[i] = raw.data()[i] * scale;
  return out;
}

RecordingWriter::RecordingWriter(const fs::path& dir, const StreamIntrinsics& intrinsics)
    : dir_(dir), intrinsics_(intrinsics) {
  fs::create_directories(dir / "color");
  fs::create_directories(dir / "depth");
}

namespace {

// `params`: OpenCV's encoder settings; none gives its default, zlib level 1 with the run-length
// strategy, the fastest of its settings for colour.
void WritePng(const cv::Mat& m, const fs::path& file, const std::vector<int>& params = {}) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", m, bytes, params))
    throw Error(fmt::format("{}: PNG encoding failed", file.string()));
  WriteFileAtomic(file,
                  std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace

void RecordingWriter::WriteFrame(int index, const Image<std::uint8_t>& color,
                                 const Image<std::uint16_t>& depth) {
  const auto& c = intrinsics_.camera;
  if (color.width() != c.width || color.height() != c.height || color.channels() != 3 ||
      depth.width() != c.width || depth.height() != c.height || depth.channels() != 1)
    throw Error(fmt::format("recording: frame {} is {}x{}x{} / {}x{}, expected {}x{}", index,
                            color.width(), color.height(), color.channels(), depth.width(),
                            depth.height(), c.width, c.height));
  cv::Mat rgb(c.height, c.width, CV_8UC3, const_cast<std::uint8_t*>(color.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  const std::string name = FrameName(index) + ".png";
  // Depth first: a colour frame marks the frame as written (HasFrame checks both).
  // Noisy 16-bit depth has few runs: Huffman coding alone is faster than run-length matching
  // and as small (measured on the 60-s demonstration's frames: 12 against 14 ms, 593 against
  // 598 KB).
  WritePng(cv::Mat(c.height, c.width, CV_16UC1, const_cast<std::uint16_t*>(depth.data())),
           dir_ / "depth" / name,
           {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY});
  WritePng(bgr, dir_ / "color" / name);
}

bool RecordingWriter::HasFrame(int index) const {
  const std::string name = FrameName(index) + ".png";
  return fs::exists(dir_ / "color" / name) && fs::exists(dir_ / "depth" / name);
}

void RecordingWriter::Finish(const std::vector<double>& timestamps_s) {
  std::string csv = "frame,timestamp_s\n";
  for (std::size_t i = 0; i < timestamps_s.size(); ++i)
    csv += fmt::format("{},{:.6f}\n", i, timestamps_s[i]);
  WriteFileAtomic(dir_ / "timestamps.csv", csv);
  WriteFileAtomic(dir_ / "intrinsics.json", IntrinsicsToJson(intrinsics_));
}

std::string DescribeRecording(const Recording& rec, int sample_frames) {
  const auto& c = rec.intrinsics.camera;
  const std::string source = rec.bag                    ? "RealSense bag"
                             : !rec.color_video.empty() ? "colour video + depth folder"
                                                        : "folder";
  const double duration = rec.frames.empty() ? 0 : rec.frames.back().timestamp_s;
  std::string s = fmt::format(
      "{}: {}\n{} frames, {:.2f} FPS, {:.2f} s\n{}x{}, fx {:.2f} fy {:.2f} ppx {:.2f} ppy {:.2f}, "
      "{} [{:.4g} {:.4g} {:.4g} {:.4g} {:.4g}]\ndepth scale {} m per unit\n",
      rec.dir.string(), source, rec.frames.size(), rec.fps(), duration, c.width, c.height, c.fx,
      c.fy, c.cx, c.cy, rec.intrinsics.model, rec.intrinsics.coeffs[0], rec.intrinsics.coeffs[1],
      rec.intrinsics.coeffs[2], rec.intrinsics.coeffs[3], rec.intrinsics.coeffs[4],
      rec.intrinsics.depth_scale);
  if (rec.bag) {
    const auto& d = rec.bag->depth_camera;
    if (rec.bag->color_from_depth)
      s += fmt::format("depth camera {}x{} fx {:.2f}, registered to colour (baseline {:.1f} mm)\n",
                       d.width, d.height, d.fx,
                       1000 * rec.bag->color_from_depth->translation().norm());
    else
      s += "depth already aligned to colour\n";
  }
  const int n = static_cast<int>(rec.frames.size());
  const int k = std::min(std::max(sample_frames, 1), n);
  std::size_t valid = 0, total = 0;
  for (int i = 0; i < k; ++i) {
    const auto& f = rec.frames[static_cast<std::size_t>(k == 1 ? 0 : i * (n - 1) / (k - 1))];
    ReadColor(rec, f);
    const Image<float> depth = ReadDepthMetres(rec, f);
    for (std::size_t p = 0; p < depth.size(); ++p) valid += depth.data()[p] > 0;
    total += depth.size();
  }
  s +=
      fmt::format("valid depth {:.1f}% over {} frames\n",
                  total ? 100.0 * static_cast<double>(valid) / static_cast<double>(total) : 0.0, k);
  return s;
}

void ConvertToFolder(const Recording& rec, const fs::path& out) {
  RecordingWriter writer(out, rec.intrinsics);
  std::vector<double> times;
  for (std::size_t i = 0; i < rec.frames.size(); ++i) {
    const FrameFiles& f = rec.frames[i];
    times.push_back(f.timestamp_s - rec.frames.front().timestamp_s);
    if (writer.HasFrame(static_cast<int>(i))) continue;
    writer.WriteFrame(static_cast<int>(i), ReadColor(rec, f), ReadDepthRaw(rec, f));
  }
  writer.Finish(times);
}

}  // namespace cad2skill::recording
