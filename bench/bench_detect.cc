// Milliseconds per frame of the detector runtime on a YOLOv8n-sized OBB network (built here
// with random weights, as Ultralytics exports it, then patched for OpenCV 4.6), on 1 and 2
// threads. Reference measured on this kind of machine: about 146 ms per 640x640 frame on one
// thread in OpenCV DNN.
//
//   bench_detect [--size 640] [--frames 20] [--classes 6] [--clean]
// --clean builds the graph without the stock-export patterns (no patching needed).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "detect/detector.h"
#include "detect/onnx_builder.h"

int main(int argc, char** argv) {
  using namespace cad2skill::detect;
  int size = 640, frames = 20, classes = 6;
  bool clean = false;
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--clean")) clean = true;
  for (int i = 1; i + 1 < argc; ++i) {
    if (!std::strcmp(argv[i], "--size")) size = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--frames")) frames = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--classes")) classes = std::atoi(argv[i + 1]);
  }
  constexpr double kReferenceMs = 146.0;  // 640x640, 1 thread, OpenCV DNN, this machine
  YoloGraphSpec spec;
  spec.num_classes = classes;
  spec.image_size = size;
  spec.chunk_as_slices = !clean;
  spec.identity_weights = !clean;
  spec.stride_as_row = !clean;
  const auto t_build = std::chrono::steady_clock::now();
  OnnxModel model = OnnxModel::FromBytes(BuildYoloGraph(spec), "yolov8n-obb (random weights)");
  Detector detector = Detector::FromModel(std::move(model));
  const double load_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_build).count();
  std::printf(
      "YOLOv8n-OBB graph %dx%d, %d classes, %d anchors; built, patched and loaded in %.0f ms\n",
      size, size, classes, detector.num_anchors(), load_ms);
  for (const auto& line : detector.patch_log()) std::printf("  patch: %s\n", line.c_str());
  cv::Mat image(480, 640, CV_8UC3);
  cv::randu(image, 0, 255);
  Letterbox l;
  const cv::Mat blob = detector.Preprocess(image, PreprocessMode::kPredict, &l);
  for (int threads : {1, 2}) {
    cv::setNumThreads(threads);
    detector.Forward(blob);  // warm-up
    std::vector<double> fwd, full;
    for (int f = 0; f < frames; ++f) {
      const auto t0 = std::chrono::steady_clock::now();
      detector.Forward(blob);
      const auto t1 = std::chrono::steady_clock::now();
      detector.Detect(image);
      const auto t2 = std::chrono::steady_clock::now();
      fwd.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      full.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    }
    std::sort(fwd.begin(), fwd.end());
    std::sort(full.begin(), full.end());
    const double med = fwd[fwd.size() / 2], med_full = full[full.size() / 2];
    std::printf(
        "threads %d: forward median %.1f ms (min %.1f), detect (letterbox+forward+decode) "
        "median %.1f ms; reference/forward = %.2f\n",
        threads, med, fwd.front(), med_full, kReferenceMs / med);
  }
  return 0;
}
