#include "detect/run.h"

#include <fnmatch.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/image_check.h"
#include "core/io.h"
#include "core/log.h"
#include "core/temp_files.h"
#include "core/timer.h"
#include "detect/dataset.h"
#include "detect/plots.h"

namespace cad2skill::detect {
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
namespace {

bool IsVideoFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".mp4" || ext == ".avi" || ext == ".mov" || ext == ".mkv" || ext == ".webm" ||
         ext == ".m4v";
}

bool HasGlob(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

Json DetectionJson(const Detection& d, const std::vector<std::string>& names) {
  Json corners = Json::array();
  for (const auto& c : d.box.Corners()) corners.push_back({c.x(), c.y()});
  return {{"class_id", d.class_id},
          {"class", d.class_id < static_cast<int>(names.size())
                        ? names[static_cast<std::size_t>(d.class_id)]
                        : ""},
          {"confidence", d.confidence},
          {"center", {d.box.center.x(), d.box.center.y()}},
          {"size", {d.box.width, d.box.height}},
          {"angle_rad", d.box.angle_rad},
          {"corners", corners}};
}

Json SummaryJson(const MetricsSummary& s) {
  Json classes = Json::array();
  for (const auto& c : s.classes) {
    classes.push_back({{"class_id", c.class_id},
                       {"name", c.name},
                       {"images", c.images},
                       {"instances", c.instances},
                       {"precision", c.precision},
                       {"recall", c.recall},
                       {"f1", c.f1},
                       {"map50", c.Ap50()},
                       {"map50_95", c.Ap50To95()},
                       {"ap", c.ap}});
  }
  const auto size_json = [](const SizeRecall& r) {
    return Json{
        {"instances", r.instances}, {"found_at_best_f1", r.found_at_best}, {"found", r.found}};
  };
  Json by_size = Json::array();
  for (std::size_t k = 0; k < s.size_recall.size(); ++k) {
    Json c = size_json(s.size_recall[k]);
    c["name"] = s.classes[k].name;
    by_size.push_back(c);
  }
  return {{"images", s.images},
          {"instances", s.instances},
          {"precision", s.precision},
          {"recall", s.recall},
          {"map50", s.map50},
          {"map75", s.map75},
          {"map50_95", s.map50_95},
          {"fitness", s.Fitness()},
          {"best_f1_confidence", s.best_confidence},
          {"classes", classes},
          {"recall_by_size",
           {{"size_edges_px", kSizeEdgesPx},
            {"iou", 0.5},
            {"all", size_json(s.size_recall_all)},
            {"classes", by_size}}}};
}

}  // namespace

FrameSource::FrameSource(const std::vector<std::string>& sources) {
  if (sources.empty()) throw UsageError("no SOURCE given: pass images, folders, globs or videos");
  for (const auto& s : sources) {
    const fs::path p = s;
    if (HasGlob(s)) {
      const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
      if (!fs::is_directory(dir)) throw Error("glob " + s + ": folder not found: " + dir.string());
      std::vector<fs::path> matches;
      for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() &&
            ::fnmatch(p.filename().c_str(), e.path().filename().c_str(), 0) == 0)
          matches.push_back(e.path());
      std::sort(matches.begin(), matches.end());
      if (matches.empty()) throw Error("glob " + s + " matches no file");
      for (const auto& m : matches) items_.push_back({m, IsVideoFile(m)});
    } else if (fs::is_directory(p)) {
      // A recording folder reads its colour frames.
      const fs::path folder = fs::is_directory(p / "color") ? p / "color" : p;
      const auto images = ListImages(folder);
      if (images.empty()) throw Error("no images in folder " + folder.string());
      for (const auto& m : images) items_.push_back({m, false});
    } else if (fs::is_regular_file(p)) {
      if (!IsImageFile(p) && !IsVideoFile(p))
        throw Error(
            s + ": not an image (jpg, png, bmp, tif, webp) or video (mp4, avi, mov, mkv, webm)");
      items_.push_back({p, IsVideoFile(p)});
    } else {
      throw Error("source not found: " + s);
    }
  }
  for (const auto& item : items_) {
    if (!item.video) {
      ++total_;
      continue;
    }
    cv::VideoCapture cap(item.path.string());
    if (!cap.isOpened()) throw Error("cannot open video " + item.path.string());
    total_ += std::max(0, static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT)));
  }
}

FrameSource::~FrameSource() = default;

std::string FrameSource::UniqueName(const std::string& stem) {
  const int n = used_names_[stem]++;
  return n == 0 ? stem : fmt::format("{}_{}", stem, n);
}

bool FrameSource::Next(Frame& frame) {
  while (next_item_ < items_.size()) {
    const Item& item = items_[next_item_];
    if (!item.video) {
      ++next_item_;
      frame.source = item.path;
      frame.index = 0;
      try {
        CheckImageFile(item.path);
        frame.bgr = cv::imread(item.path.string(), cv::IMREAD_COLOR);
        if (frame.bgr.empty()) throw Error(item.path.string() + ": cannot decode image");
      } catch (const Error& e) {
        log::Warn("detect: skipped: {}", e.what());
        skipped_.push_back(e.what());
        continue;
      }
      frame.name = UniqueName(item.path.stem().string());
      return true;
    }
    if (!capture_) {
      capture_ = std::make_unique<cv::VideoCapture>(item.path.string());
      video_frame_ = 0;
      if (!capture_->isOpened()) throw Error("cannot open video " + item.path.string());
    }
    cv::Mat img;
    if (capture_->read(img) && !img.empty()) {
      frame.source = item.path;
      frame.index = video_frame_++;
      frame.bgr = img;
      frame.name = UniqueName(fmt::format("{}_{:06d}", item.path.stem().string(), frame.index));
      return true;
    }
    capture_.reset();
    ++next_item_;
  }
  return false;
}

std::vector<std::string> ReadNamesFromDataYaml(const fs::path& yaml) {
  return ReadDataYaml(yaml, "").names;
}

std::string ObbTextLine(const Detection& d, int width, int height) {
  std::string line = std::to_string(d.class_id);
  for (const auto& c : d.box.Corners())
    line += fmt::format(" {:.6g} {:.6g}", c.x() / width, c.y() / height);
  return line + fmt::format(" {:.6g}", d.confidence);
}

void DrawDetections(cv::Mat& img, const std::vector<Detection>& dets,
                    const std::vector<std::string>& names) {
  const int thickness = std::max(1, static_cast<int>(std::lround((img.cols + img.rows) * 0.0015)));
  for (const auto& d : dets) {
    std::vector<cv::Point> pts;
    for (const auto& c : d.box.Corners())
      pts.emplace_back(static_cast<int>(std::lround(c.x())), static_cast<int>(std::lround(c.y())));
    const cv::Scalar color = ClassColor(d.class_id);
    cv::polylines(img, pts, true, color, thickness, cv::LINE_AA);
    const std::string name = d.class_id < static_cast<int>(names.size())
                                 ? names[static_cast<std::size_t>(d.class_id)]
                                 : std::to_string(d.class_id);
    const std::string label = fmt::format("{} {:.2f}", name, d.confidence);
    const auto top =
        *std::min_element(pts.begin(), pts.end(), [](auto a, auto b) { return a.y < b.y; });
    int baseline = 0;
    const double scale = std::max(0.4, thickness / 3.0);
    const cv::Size sz = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
    const cv::Point org(std::clamp(top.x, 0, std::max(0, img.cols - sz.width)),
                        std::max(sz.height + 2, top.y - 3));
    cv::rectangle(img, {org.x, org.y - sz.height - 2}, {org.x + sz.width, org.y + baseline}, color,
                  cv::FILLED);
    cv::putText(img, label, org, cv::FONT_HERSHEY_SIMPLEX, scale, {255, 255, 255}, 1, cv::LINE_AA);
  }
}

DetectRunSummary RunDetect(const DetectRunOptions& options) {
  if (options.out.empty()) throw UsageError("detect needs --out");
  DetectorOptions dopts;
  dopts.names = options.names;
  dopts.threads = options.threads;
  Detector detector = Detector::Load(options.model, dopts);
  FrameSource frames(options.sources);
  const fs::path out = options.out;
  fs::create_directories(out / "labels");
  fs::create_directories(out / "json");
  if (options.overlays) fs::create_directories(out / "overlays");
  DetectRunSummary summary;
  // A video overlay is written under a temporary name (guarded for a clean stop) and renamed
  // when its video ends: a stopped run leaves no half-written video under the final name.
  std::unique_ptr<cv::VideoWriter> writer;
  std::unique_ptr<TemporaryGuard> writer_guard;
  fs::path writer_source, writer_tmp, writer_final;
  auto finish_video = [&] {
    if (!writer) return;
    writer.reset();
    fs::rename(writer_tmp, writer_final);
    writer_guard.reset();
  };
  Frame frame;
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  while (frames.Next(frame)) {
    const auto dets = detector.Detect(frame.bgr, options.decode);
    const int w = frame.bgr.cols, h = frame.bgr.rows;
    std::string txt;
    Json list = Json::array();
    for (const auto& d : dets) {
      txt += ObbTextLine(d, w, h) + "\n";
      list.push_back(DetectionJson(d, detector.names()));
      ++summary.per_class[detector.names()[static_cast<std::size_t>(d.class_id)]];
    }
    WriteFileAtomic(out / "labels" / (frame.name + ".txt"), txt);
    const Json j = {{"source", frame.source.string()},
                    {"frame", frame.index},
                    {"width", w},
                    {"height", h},
                    {"detections", list}};
    WriteFileAtomic(out / "json" / (frame.name + ".json"), j.dump(2) + "\n");
    if (options.overlays) {
      cv::Mat overlay = frame.bgr.clone();
      DrawDetections(overlay, dets, detector.names());
      if (IsVideoFile(frame.source)) {
        if (!writer || writer_source != frame.source) {
          finish_video();
          writer_source = frame.source;
          writer_final = out / "overlays" / (frame.source.stem().string() + ".avi");
          writer_tmp =
              out / "overlays" /
              (frame.source.stem().string() + ".tmp-" + std::to_string(::getpid()) + ".avi");
          writer_guard = std::make_unique<TemporaryGuard>(writer_tmp);
          writer = std::make_unique<cv::VideoWriter>(writer_tmp.string(), cv::CAP_OPENCV_MJPEG,
                                                     cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                                                     30.0, overlay.size());
          if (!writer->isOpened()) throw Error("cannot write video " + writer_final.string());
        }
        writer->write(overlay);
      } else {
        WriteImageFile(out / "overlays" / (frame.name + ".jpg"), overlay);
      }
    }
    ++summary.frames;
    summary.detections += static_cast<int>(dets.size());
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(5)) {
      last_report = now;
      const double s = std::chrono::duration<double>(now - start).count();
      log::Info("detect: frame {}/{} ({:.1f} frames/s)", summary.frames, frames.total(),
                summary.frames / s);
    }
  }
  finish_video();
  summary.skipped = frames.skipped();
  const double seconds = SecondsSince(start);
  summary.ms_per_frame = summary.frames ? 1000.0 * seconds / summary.frames : 0.0;
  Json per_class = Json::object();
  for (const auto& [name, n] : summary.per_class) per_class[name] = n;
  const Json j = {{"model", options.model.string()},
                  {"task", TaskName(detector.task())},
                  {"names", detector.names()},
                  {"frames", summary.frames},
                  {"detections", summary.detections},
                  {"per_class", per_class},
                  {"ms_per_frame", summary.ms_per_frame},
                  {"conf", options.decode.conf},
                  {"iou", options.decode.iou},
                  {"skipped", summary.skipped}};
  WriteFileAtomic(out / "summary.json", j.dump(2) + "\n");
  log::Info("detect: {} frame(s), {} detection(s), {:.1f} ms/frame -> {}", summary.frames,
            summary.detections, summary.ms_per_frame, out.string());
  if (!summary.skipped.empty()) {
    throw Error(fmt::format(
        "detect: {} image(s) could not be read and were skipped (each named above and in {}); "
        "the other {} frame(s) are done",
        summary.skipped.size(), (out / "summary.json").string(), summary.frames));
  }
  return summary;
}

namespace {

// Scores `predict(image, item)` on every image of `set`.
ValidationReport Score(
    const LabelledSet& set, const std::vector<std::string>& names, bool polygon,
    const std::function<std::vector<Detection>(const cv::Mat&, const LabelledImage&)>& predict) {
  DetectionMetrics metrics(names, IouKind::kProb);
  std::optional<DetectionMetrics> poly;
  if (polygon) poly.emplace(names, IouKind::kPolygon);
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  int done = 0;
  for (const auto& item : set.images) {
    CheckImageFile(item.image);
    const cv::Mat img = cv::imread(item.image.string(), cv::IMREAD_COLOR);
    if (img.empty()) throw Error(item.image.string() + ": cannot decode image");
    const auto labels =
        ReadObbLabels(item.label, img.cols, img.rows, static_cast<int>(names.size()));
    auto preds = predict(img, item);
    if (poly) poly->AddImage(preds, labels);
    metrics.AddImage(std::move(preds), labels);
    ++done;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(5)) {
      last_report = now;
      log::Info("val: image {}/{}", done, set.images.size());
    }
  }
  const double seconds = SecondsSince(start);
  ValidationReport report;
  report.names = names;
  report.metrics = metrics.Compute();
  report.confusion = metrics.confusion();
  report.ms_per_image =
      set.images.empty() ? 0.0 : 1000.0 * seconds / static_cast<double>(set.images.size());
  report.table = FormatMetricsTable(report.metrics);
  report.size_table = FormatSizeRecallTable(report.metrics);
  if (poly) report.polygon = poly->Compute();
  return report;
}

}  // namespace

ValidationReport EvaluateDetector(Detector& detector, const LabelledSet& set,
                                  const DecodeOptions& decode_in, bool polygon) {
  DecodeOptions decode = decode_in;
  decode.multi_label = true;
  return Score(set, detector.names(), polygon, [&](const cv::Mat& img, const LabelledImage&) {
    return detector.Detect(img, decode, PreprocessMode::kValidate);
  });
}

std::string FormatMetricsTable(const MetricsSummary& s) {
  std::string t = fmt::format("{:>22}{:>11}{:>11}{:>11}{:>11}{:>11}{:>11}\n", "Class", "Images",
                              "Instances", "P", "R", "mAP50", "mAP50-95");
  t += fmt::format("{:>22}{:>11}{:>11}{:>11.3g}{:>11.3g}{:>11.3g}{:>11.3g}\n", "all", s.images,
                   s.instances, s.precision, s.recall, s.map50, s.map50_95);
  for (const auto& c : s.classes)
    t += fmt::format("{:>22}{:>11}{:>11}{:>11.3g}{:>11.3g}{:>11.3g}{:>11.3g}\n", c.name, c.images,
                     c.instances, c.precision, c.recall, c.Ap50(), c.Ap50To95());
  return t;
}

std::string FormatSizeRecallTable(const MetricsSummary& s) {
  std::string t = fmt::format(
      "Recall at IoU 0.5 by label size (square root of the box's area, px): found at the best-F1 "
      "confidence {:.3f} / at any confidence (labels)\n{:>22}",
      s.best_confidence, "Class");
  for (int b = 0; b < kNumSizeBins; ++b) {
    const auto i = static_cast<std::size_t>(b);
    std::string range;
    if (b == 0) {
      range = fmt::format("<{:g}", kSizeEdgesPx[0]);
    } else if (b == kNumSizeBins - 1) {
      range = fmt::format(">={:g}", kSizeEdgesPx[i - 1]);
    } else {
      range = fmt::format("{:g}-{:g}", kSizeEdgesPx[i - 1], kSizeEdgesPx[i]);
    }
    t += fmt::format("{:>19}", range);
  }
  t += "\n";
  const auto row = [&](const std::string& name, const SizeRecall& r) {
    t += fmt::format("{:>22}", name);
    for (std::size_t b = 0; b < static_cast<std::size_t>(kNumSizeBins); ++b) {
      if (r.instances[b] == 0) {
        t += fmt::format("{:>19}", "-");
        continue;
      }
      const double n = r.instances[b];
      t += fmt::format("{:>19}", fmt::format("{:.2f}/{:.2f} ({})", r.found_at_best[b] / n,
                                             r.found[b] / n, r.instances[b]));
    }
    t += "\n";
  };
  row("all", s.size_recall_all);
  for (std::size_t k = 0; k < s.classes.size() && k < s.size_recall.size(); ++k)
    row(s.classes[k].name, s.size_recall[k]);
  return t;
}

ValidationReport RunValidation(const ValidateRunOptions& o) {
  if (o.out.empty()) throw UsageError("val needs --out");
  LabelledSet set;
  if (!o.data_yaml.empty()) {
    set = ReadDataYaml(o.data_yaml, o.split);
  } else if (!o.images.empty()) {
    if (o.labels.empty()) throw UsageError("--images needs --labels");
    set = ReadImageFolder(o.images, o.labels);
  } else {
    throw UsageError("val needs --data DATA.yaml or --images DIR --labels DIR");
  }
  if (set.images.empty()) throw Error("no images to validate on");
  std::vector<std::string> names = !o.names.empty() ? o.names : set.names;
  std::optional<Detector> detector;
  if (o.predictions.empty()) {
    if (o.model.empty()) throw UsageError("val needs --model M.onnx, or --predictions DIR");
    DetectorOptions dopts;
    dopts.names = names;
    dopts.threads = o.threads;
    detector.emplace(Detector::Load(o.model, dopts));
    if (!names.empty() && names.size() != detector->names().size())
      throw Error("class count mismatch: the dataset has " + std::to_string(names.size()) +
                  " classes, the model " + o.model.string() + " has " +
                  std::to_string(detector->names().size()));
    names = detector->names();
  } else if (!fs::is_directory(o.predictions)) {
    throw Error("predictions folder not found: " + o.predictions.string());
  }
  if (names.empty()) throw UsageError("no class names: pass --names or --data");
  DecodeOptions decode;
  decode.conf = o.conf;
  decode.iou = o.iou;
  decode.max_det = o.max_det;
  decode.multi_label = true;
  fs::create_directories(o.out);
  if (o.save_predictions) fs::create_directories(o.out / "predictions");
  const int nc = static_cast<int>(names.size());
  ValidationReport report =
      Score(set, names, o.polygon, [&](const cv::Mat& img, const LabelledImage& item) {
        std::vector<Detection> preds;
        if (detector) {
          preds = detector->Detect(img, decode, PreprocessMode::kValidate);
        } else {
          fs::path p = o.predictions / item.image.filename();
          p.replace_extension(".txt");
          preds = ReadObbPredictions(p, img.cols, img.rows, nc);
        }
        if (o.save_predictions) {
          std::string txt;
          for (const auto& d : preds) txt += ObbTextLine(d, img.cols, img.rows) + "\n";
          fs::path p = o.out / "predictions" / item.image.filename();
          p.replace_extension(".txt");
          WriteFileAtomic(p, txt);
        }
        return preds;
      });
  Json j = {
      {"model", o.model.string()},
      {"source", !o.data_yaml.empty() ? o.data_yaml.string() + ":" + o.split : o.images.string()},
      {"iou_kind", "probiou"},
      {"conf", o.conf},
      {"iou", o.iou},
      {"ms_per_image", report.ms_per_image},
      {"metrics", SummaryJson(report.metrics)},
      {"confusion_matrix", report.confusion}};
  if (report.polygon) j["polygon_iou_metrics"] = SummaryJson(*report.polygon);
  WriteFileAtomic(o.out / "metrics.json", j.dump(2) + "\n");
  WriteFileAtomic(
      o.out / "metrics.txt",
      report.table + "\n" + report.size_table +
          (report.polygon ? "\npolygon IoU:\n" + FormatMetricsTable(*report.polygon) : ""));
  WriteImageFile(o.out / "PR_curve.png",
                 PlotPrCurve(report.metrics, "Precision-Recall (probiou 0.5)"));
  if (report.polygon)
    WriteImageFile(o.out / "PR_curve_polygon.png",
                   PlotPrCurve(*report.polygon, "Precision-Recall (polygon IoU 0.5)"));
  WriteImageFile(o.out / "confusion_matrix.png", PlotConfusionMatrix(report.confusion, names));
  return report;
}

}  // namespace cad2skill::detect
