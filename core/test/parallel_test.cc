#include "core/parallel.h"

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace cad2skill {
namespace {

TEST(ParallelFor, RunsEveryItemOnceOnAnyNumberOfThreads) {
  for (const int threads : {0, 1, 2, 7}) {
    SCOPED_TRACE(threads);
    std::vector<std::atomic<int>> runs(1000);
    ParallelFor(runs.size(), threads, [&](std::size_t i) { ++runs[i]; });
    for (const auto& r : runs) EXPECT_EQ(r.load(), 1);
  }
  int calls = 0;
  ParallelFor(0, 2, [&](std::size_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

// Items 3 and 11 throw: the caller sees item 3's error whatever the scheduling, and the items
// after it still ran.
TEST(ParallelFor, RethrowsTheLowestIndexsErrorAfterAllItems) {
  for (int round = 0; round < 20; ++round) {
    std::atomic<int> done{0};
    try {
      ParallelFor(40, 2, [&](std::size_t i) {
        if (i == 3 || i == 11) throw std::runtime_error("item " + std::to_string(i));
        ++done;
      });
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 3");
    }
    EXPECT_EQ(done.load(), 38);
  }
}

}  // namespace
}  // namespace cad2skill
