#include "pipeline/report.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill::pipeline {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::json;

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::vector<std::vector<std::string>> ReadCsv(const fs::path& file) {
  std::vector<std::vector<std::string>> rows;
  if (!fs::exists(file)) return rows;
  std::istringstream in(ReadFile(file));
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    std::vector<std::string> row;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}

std::string Num(double v, int digits = 3) { return fmt::format("{:.{}f}", v, digits); }

// One table in both HTML and Markdown.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string Html() const {
    std::string s = "<table>\n<tr>";
    for (const auto& h : header) s += "<th>" + Escape(h) + "</th>";
    s += "</tr>\n";
    for (const auto& r : rows) {
      s += "<tr>";
      for (const auto& c : r) s += "<td>" + Escape(c) + "</td>";
      s += "</tr>\n";
    }
    return s + "</table>\n";
  }
  std::string Markdown() const {
    std::string s = "|";
    for (const auto& h : header) s += " " + h + " |";
    s += "\n|";
    for (std::size_t i = 0; i < header.size(); ++i) s += "---|";
    s += "\n";
    for (const auto& r : rows) {
      s += "|";
      for (const auto& c : r) s += " " + c + " |";
      s += "\n";
    }
    return s;
  }
};

class Page {
 public:
  explicit Page(fs::path dir) : dir_(std::move(dir)) { fs::create_directories(dir_ / "img"); }
  void Section(const std::string& title) {
    html_ += "<h2>" + Escape(title) + "</h2>\n";
    md_ += "\n## " + title + "\n\n";
  }
  void Text(const std::string& text) {
    html_ += "<p>" + Escape(text) + "</p>\n";
    md_ += text + "\n\n";
  }
  void Add(const Table& t) {
    html_ += t.Html();
    md_ += t.Markdown() + "\n";
  }
  // Copies the image beside the page; a missing image is left out (and said).
  void Image(const fs::path& file, const std::string& caption) {
    if (!fs::exists(file)) return;
    const std::string name = fmt::format("{:03d}_{}", images_++, file.filename().string());
    fs::copy_file(file, dir_ / "img" / name, fs::copy_options::overwrite_existing);
    html_ +=
        fmt::format("<figure><img src=\"img/{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                    Escape(name), Escape(caption), Escape(caption));
    md_ += fmt::format("- {}: `report/img/{}`\n", caption, name);
  }
  void BeginGallery() { html_ += "<div class=\"gallery\">\n"; }
  void EndGallery() {
    html_ += "</div>\n";
    md_ += "\n";
  }
  std::string html_, md_;

 private:
  fs::path dir_;
  int images_ = 0;
};

constexpr const char* kStyle = R"(
body { font-family: sans-serif; max-width: 1200px; margin: 2em auto; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f2f2f2; }
figure { display: inline-block; margin: 0.4em; vertical-align: top; }
figure img { max-width: 560px; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
.ok { color: #070; } .bad { color: #a00; }
)";

// Sets data-* attributes on <body> once loaded: how many images there are and how many decoded,
// and how many tables. The browser test reads them back from the DOM.
constexpr const char* kCheckScript = R"(
<script>
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; ++i) if (imgs[i].complete && imgs[i].naturalWidth > 0) ++ok;
  document.body.setAttribute('data-images', String(imgs.length));
  document.body.setAttribute('data-images-loaded', String(ok));
  document.body.setAttribute('data-tables', String(document.getElementsByTagName('table').length));
});
</script>
)";

}  // namespace

nlohmann::json ReadJsonIfPresent(const fs::path& file) {
  if (!fs::exists(file)) return nlohmann::json();
  try {
    return nlohmann::json::parse(ReadFile(file));
  } catch (const std::exception&) {
    return nlohmann::json();
  }
}

namespace {

// Stages and their times.
void StagesSection(Page& page, const ReportInputs& in) {
  page.Section("Stages");
  {
    Table t{{"stage", "status", "seconds"}, {}};
    double total = 0;
    for (const auto& s : in.stages) {
      if (s.name == "report") continue;
      t.rows.push_back({s.name, s.status, s.seconds > 0 ? Num(s.seconds, 1) : "-"});
      total += s.seconds;
    }
    t.rows.push_back({"all", "", Num(total, 1)});
    page.Add(t);
    page.Text("Seconds are those of the run that made each stage; a skipped stage was unchanged.");
  }
}

// The dataset's statistics, class histogram and samples.
void DatasetSection(Page& page, const ReportInputs& in) {
  page.Section("Dataset");
  const Json stats = ReadJsonIfPresent(in.run / "dataset" / "report" / "stats.json");
  if (stats.is_object()) {
    page.Text(
        fmt::format("{} scenes; {} train and {} val images; {} labelled instances ({:.1f} per "
                    "image), {} left out as too occluded.",
                    stats.value("scenes", 0), stats["images"].value("train", 0),
                    stats["images"].value("val", 0), stats.value("labelled_instances", 0),
                    stats.value("labels_per_image", 0.0), stats.value("instances_left_out", 0)));
    Table t{{"class", "instances", "mean visible fraction"}, {}};
    for (const auto& c : stats["classes"])
      t.rows.push_back({c.value("name", "?"), std::to_string(c.value("instances", 0)),
                        Num(c.value("mean_visible_fraction", 0.0), 2)});
    page.Add(t);
    page.BeginGallery();
    page.Image(in.run / "dataset" / "report" / "class_histogram.png", "instances per class");
    std::vector<fs::path> samples;
    if (fs::is_directory(in.run / "dataset" / "report" / "samples"))
      for (const auto& e : fs::directory_iterator(in.run / "dataset" / "report" / "samples"))
        if (e.path().extension() == ".png") samples.push_back(e.path());
    std::sort(samples.begin(), samples.end());
    if (samples.size() > 6) samples.resize(6);
    for (const auto& s : samples) page.Image(s, "sample " + s.stem().string() + " with its boxes");
    page.EndGallery();
  } else {
    page.Text("Not generated yet.");
  }
}

// The epochs' losses and metrics.
void TrainingSection(Page& page, const ReportInputs& in) {
  page.Section("Training");
  const auto results = ReadCsv(in.run / "train" / "results.csv");
  if (results.size() >= 2) {
    const auto& head = results.front();
    const auto col = [&](const std::string& name) {
      return static_cast<std::size_t>(std::find(head.begin(), head.end(), name) - head.begin());
    };
    Table t{
        {"epoch", "box loss", "cls loss", "dfl loss", "P", "R", "mAP50", "mAP50-95", "s", "img/s"},
        {}};
    for (std::size_t r = 1; r < results.size(); ++r) {
      const auto& row = results[r];
      std::vector<std::string> cells;
      for (const char* name : {"epoch", "train/box_loss", "train/cls_loss", "train/dfl_loss",
                               "metrics/precision(B)", "metrics/recall(B)", "metrics/mAP50(B)",
                               "metrics/mAP50-95(B)", "seconds", "images_per_second"}) {
        const std::size_t c = col(name);
        cells.push_back(c < row.size() ? row[c] : "");
      }
      t.rows.push_back(cells);
    }
    page.Add(t);
    page.BeginGallery();
    page.Image(in.run / "train" / "loss.png", "training losses");
    page.Image(in.run / "train" / "metrics.png", "validation metrics per epoch");
    page.EndGallery();
  } else {
    page.Text("Not trained yet.");
  }
}

// `val`'s recall at IoU 0.5 by label size, if the metrics have it.
void SizeRecallTable(Page& page, const Json& metrics) {
  if (!metrics.contains("recall_by_size")) return;
  const Json& rs = metrics["recall_by_size"];
  const auto edges = rs.value("size_edges_px", std::vector<double>{});
  if (edges.empty() || !rs.contains("all")) return;
  Table t{{"class"}, {}};
  for (std::size_t b = 0; b <= edges.size(); ++b) {
    if (b == 0) {
      t.header.push_back(fmt::format("< {:g} px", edges[0]));
    } else if (b == edges.size()) {
      t.header.push_back(fmt::format(">= {:g} px", edges[b - 1]));
    } else {
      t.header.push_back(fmt::format("{:g}-{:g} px", edges[b - 1], edges[b]));
    }
  }
  const auto row = [&](const std::string& name, const Json& r) {
    std::vector<std::string> cells = {name};
    const auto n = r.value("instances", std::vector<int>{});
    const auto best = r.value("found_at_best_f1", std::vector<int>{});
    const auto any = r.value("found", std::vector<int>{});
    for (std::size_t b = 0; b <= edges.size(); ++b) {
      if (b >= n.size() || b >= best.size() || b >= any.size() || n[b] == 0) {
        cells.push_back("-");
        continue;
      }
      const double count = n[b];
      cells.push_back(fmt::format("{:.2f} / {:.2f} ({})", best[b] / count, any[b] / count, n[b]));
    }
    t.rows.push_back(cells);
  };
  row("all", rs["all"]);
  for (const auto& c : rs.value("classes", Json::array())) row(c.value("name", "?"), c);
  page.Text(
      "Recall at IoU 0.5 by label size (the square root of the label box's area in pixels): "
      "found at the best-F1 confidence / found at any confidence (labels).");
  page.Add(t);
}

// Validation on the held-out split (the paper's Table 3).
void ValidationSection(Page& page, const ReportInputs& in) {
  page.Section("Validation on the held-out split");
  const Json val = ReadJsonIfPresent(in.run / "validate" / "metrics.json");
  if (val.is_object() && val.contains("metrics")) {
    const Json& m = val["metrics"];
    Table t{{"class", "images", "instances", "P", "R", "mAP50", "mAP50-95"}, {}};
    t.rows.push_back({"all", std::to_string(m.value("images", 0)),
                      std::to_string(m.value("instances", 0)), Num(m.value("precision", 0.0)),
                      Num(m.value("recall", 0.0)), Num(m.value("map50", 0.0)),
                      Num(m.value("map50_95", 0.0))});
    for (const auto& c : m["classes"])
      t.rows.push_back({c.value("name", "?"), std::to_string(c.value("images", 0)),
                        std::to_string(c.value("instances", 0)), Num(c.value("precision", 0.0)),
                        Num(c.value("recall", 0.0)), Num(c.value("map50", 0.0)),
                        Num(c.value("map50_95", 0.0))});
    page.Add(t);
    SizeRecallTable(page, m);
    page.Text(
        fmt::format("{:.1f} ms per image (OpenCV DNN, CPU).", val.value("ms_per_image", 0.0)));
    page.BeginGallery();
    page.Image(in.run / "validate" / "PR_curve.png", "precision-recall curves (IoU 0.5)");
    page.Image(in.run / "validate" / "confusion_matrix.png", "confusion matrix");
    page.EndGallery();
  } else {
    page.Text("Not validated yet.");
  }
}

// The demonstration: the recording, its depth and every class's detection rates.
void DetectionRatesSection(Page& page, const ReportInputs& in) {
  page.Section("Demonstration");
  const Json rates = ReadJsonIfPresent(in.run / "imitate" / "detection_rates.json");
  page.Text(fmt::format("Recording: {} ({}).", in.recording.string(),
                        in.simulated ? "simulated" : "the user's"));
  const Json demo = ReadJsonIfPresent(in.run / "demo" / "demo_summary.json");
  if (demo.is_object() && demo.contains("hand_depth_valid"))
    page.Text(fmt::format(
        "{} frames ({:.1f} s); valid depth on the hand {:.1f}%, on the objects "
        "{:.1f}%.",
        demo.value("frames", 0), demo.value("duration_s", 0.0),
        100 * demo.value("hand_depth_valid", 0.0), 100 * demo.value("object_depth_valid", 0.0)));
  if (rates.is_object()) {
    const std::string hand = rates.value("hand_source", "detections");
    page.Text(fmt::format("The hand from {}.",
                          hand == "foreground"
                              ? "the RGB-D foreground (no hand model: the arm entering the view)"
                          : hand == "model" ? "a separate hand model"
                                            : "the detector's hand class"));
    Table t{{"class", "frames tracked", "rate", "frames detected (confident)", "gate rejections"},
            {}};
    for (const auto& c : rates["classes"])
      t.rows.push_back({c.value("name", "?"), std::to_string(c.value("frames_tracked", 0)),
                        fmt::format("{:.1f}%", 100 * c.value("rate", 0.0)),
                        std::to_string(c.value("frames_detected", 0)),
                        std::to_string(c.value("gate_rejected_frames", 0))});
    page.Text(fmt::format(
        "Per class over the {} frames: frames with a track (a detection accepted by the class's "
        "gate, weak ones included), and frames with a confident detection (cf. the paper's "
        "Table 4):",
        rates.value("frames", 0)));
    page.Add(t);
    if (rates.contains("hand_agreement"))
      page.Text(fmt::format(
          "Hand model vs foreground: {} of {} frames disagree (imitate/hand_agreement.csv).",
          rates["hand_agreement"].value("frames_disagreeing", 0),
          rates["hand_agreement"].value("frames_compared", 0)));
  } else {
    page.Text("Not imitated yet.");
  }
}

// The task order and the skill sequence found.
void SegmentationText(Page& page, const fs::path& imitate) {
  const Json seg = ReadJsonIfPresent(imitate / "segmentation.json");
  if (seg.is_object()) {
    std::string order;
    for (const auto& o : seg["order"]) order += (order.empty() ? "" : ", ") + o.get<std::string>();
    page.Text("Task order found: " + order + ".");
    Table t{{"#", "skill", "object", "frames"}, {}};
    int k = 0;
    for (const auto& st : seg["sequence"])
      t.rows.push_back({std::to_string(++k), st.value("skill", ""), st.value("object", ""),
                        fmt::format("{}-{}", st.value("start", 0), st.value("end", 0))});
    page.Add(t);
  }
}

// Against the simulation's ground truth (a simulated demonstration only).
void EvaluationText(Page& page, const fs::path& imitate) {
  const Json eval = ReadJsonIfPresent(imitate / "evaluation.json");
  if (eval.is_object()) {
    page.Text(fmt::format(
        "Against the simulation's ground truth: order {}; max |grasp error| {} "
        "frames, max |release error| {} frames.",
        eval.value("order_correct", false) ? "correct" : "WRONG",
        eval.value("max_grasp_error_frames", 0), eval.value("max_release_error_frames", 0)));
    Table t{{"piece", "found", "grasp error (frames)", "release error (frames)",
             "coverage (tracked / at least half visible)"},
            {}};
    for (const auto& p : eval["pieces"]) {
      const int visible = p.value("frames_half_visible", -1);
      const int tracked = p.value("frames_half_visible_tracked", 0);
      t.rows.push_back({p.value("name", "?"), p.value("found", false) ? "yes" : "no",
                        fmt::format("{:+d}", p.value("grasp_error_frames", 0)),
                        fmt::format("{:+d}", p.value("release_error_frames", 0)),
                        visible > 0 ? fmt::format("{} / {} ({:.1f}%)", tracked, visible,
                                                  100.0 * tracked / visible)
                                    : std::string("-")});
    }
    page.Add(t);
    if (eval.value("hand_frames_compared", 0) > 0)
      page.Text(fmt::format(
          "Hand track: median {:.1f} mm from the simulation's palm centre over the {} frames "
          "with the hand in view.",
          1000 * eval.value("hand_median_error_m", 0.0), eval.value("hand_frames_compared", 0)));
  }
}

// The imitation's plots: trajectories, then segmentation, then the rest.
void ImitationPlots(Page& page, const fs::path& imitate) {
  if (fs::is_directory(imitate / "plots")) {
    std::vector<fs::path> plots;
    for (const auto& e : fs::directory_iterator(imitate / "plots"))
      if (e.path().extension() == ".png") plots.push_back(e.path());
    std::sort(plots.begin(), plots.end(), [](const fs::path& a, const fs::path& b) {
      const auto rank = [](const fs::path& p) {
        const std::string s = p.filename().string();
        return s.rfind("trajectories", 0) == 0 ? 0 : s.rfind("segmentation", 0) == 0 ? 1 : 2;
      };
      return std::pair(rank(a), a.filename()) < std::pair(rank(b), b.filename());
    });
    page.BeginGallery();
    for (const auto& p : plots) page.Image(p, p.stem().string());
    page.EndGallery();
  }
}

// The robot program: the new positions and the gripper events.
void PlanSection(Page& page, const ReportInputs& in) {
  // Plan.
  page.Section("Robot program");
  const Json plan = ReadJsonIfPresent(in.run / "plan" / "plan.json");
  const auto waypoints = ReadCsv(in.run / "plan" / "waypoints.csv");
  if (plan.is_object() && waypoints.size() >= 2) {
    page.Text(
        fmt::format("Start {}; new object positions (robot frame, m):", plan["start"].dump()));
    Table objects{{"object", "x", "y", "z"}, {}};
    for (const auto& [name, p] : plan["objects"].items())
      objects.rows.push_back(
          {name, Num(p[0].get<double>()), Num(p[1].get<double>()), Num(p[2].get<double>())});
    page.Add(objects);
    page.Text(
        fmt::format("{} waypoints (plan/waypoints.csv, plan/program.script for UR arms); the "
                    "gripper events:",
                    waypoints.size() - 1));
    Table t{{waypoints.front().begin(), waypoints.front().end()}, {}};
    std::string last_gripper;
    for (std::size_t r = 1; r < waypoints.size(); ++r) {
      const auto& row = waypoints[r];
      const std::string gripper = row.size() > 4 ? row[4] : "";
      if (r == 1 || r + 1 == waypoints.size() || gripper != last_gripper) t.rows.push_back(row);
      last_gripper = gripper;
    }
    page.Add(t);
  } else {
    page.Text("Not planned yet.");
  }
}

}  // namespace

ReportFiles WriteReport(const ReportInputs& in) {
  const fs::path dir = in.run / "report";
  fs::create_directories(dir);
  fs::remove_all(dir / "img");
  Page page(dir);
  const std::string title = "cad2skill run " + fs::absolute(in.run).filename().string();
  StagesSection(page, in);
  DatasetSection(page, in);
  TrainingSection(page, in);
  ValidationSection(page, in);
  DetectionRatesSection(page, in);
  SegmentationText(page, in.run / "imitate");
  EvaluationText(page, in.run / "imitate");
  ImitationPlots(page, in.run / "imitate");
  PlanSection(page, in);

  const std::string html = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{0}</title>\n"
      "<style>{1}</style>\n</head>\n<body>\n<h1>{0}</h1>\n{2}{3}</body>\n</html>\n",
      Escape(title), kStyle, page.html_, kCheckScript);
  ReportFiles files{dir / "index.html", dir / "summary.md"};
  WriteFileAtomic(files.html, html);
  WriteFileAtomic(files.markdown, "# " + title + "\n" + page.md_);
  return files;
}

}  // namespace cad2skill::pipeline
