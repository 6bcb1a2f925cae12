// Training throughput of `cad2skill train` on a dataset: images per second fed from batches made
// before timing starts (the training loop's own ceiling), from the loader with mosaic and
// without, with the split of each feed's seconds into data wait, forward, loss and assignment,
// backward and optimizer step. Goals (issue 20, this 2-core machine, imgsz 320, batch 16,
// 2 threads): >= 17 images/s with mosaic, >= 22 without, and mosaic >= 90% of pre-made.
//
//   bench_train --data DATA.yaml [--imgsz 320] [--batch 16] [--batches 20] [--model n]
//               [--threads 0] [--cache-mb 4096] [--channels-last 1]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "core/error.h"
#include "train_export/trainer.h"

int main(int argc, char** argv) {
  using namespace cad2skill::train_export;
  TrainOptions o;
  o.image_size = 320;
  int batches = 20;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--data") {
      o.data_yaml = v;
    } else if (k == "--imgsz") {
      o.image_size = std::atoi(v.c_str());
    } else if (k == "--batch") {
      o.batch = std::atoi(v.c_str());
    } else if (k == "--batches") {
      batches = std::atoi(v.c_str());
    } else if (k == "--model") {
      o.model = v;
    } else if (k == "--threads") {
      o.threads = std::atoi(v.c_str());
    } else if (k == "--channels-last") {
      o.channels_last = v != "0";
    } else if (k == "--cache-mb") {
      o.cache_mb = static_cast<std::size_t>(std::atoll(v.c_str()));
    } else {
      std::fprintf(stderr, "bench_train: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  try {
    const auto feeds = MeasureTrainingSpeed(o, batches);
    std::printf("imgsz %d, batch %d, model %s, %s, %d timed batches per feed\n", o.image_size,
                o.batch, o.model.c_str(), o.channels_last ? "channels-last" : "contiguous",
                batches);
    std::printf("%-20s %8s %7s %8s %8s %8s %8s %8s\n", "feed", "img/s", "data", "forward", "loss",
                "backward", "step", "total s");
    for (const auto& f : feeds)
      std::printf("%-20s %8.2f %7.2f %8.2f %8.2f %8.2f %8.2f %8.2f\n", f.name.c_str(),
                  f.ImagesPerSecond(), f.stages.data, f.stages.forward, f.stages.loss,
                  f.stages.backward, f.stages.step, f.seconds);
    const double premade = feeds[0].ImagesPerSecond(), mosaic = feeds[1].ImagesPerSecond(),
                 plain = feeds[2].ImagesPerSecond();
    std::printf(
        "goals: mosaic %.2f / 17 = %.2f, no mosaic %.2f / 22 = %.2f, mosaic / pre-made = %.2f "
        "(goal 0.90)\n",
        mosaic, mosaic / 17, plain, plain / 22, mosaic / premade);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_train: %s\n", e.what());
    return 1;
  }
  return 0;
}
