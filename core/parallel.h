// A parallel loop over independent work items, for the serial stages around the renderers
// (writing one image's masks, for example).
#pragma once

#include <cstddef>
#include <functional>

namespace cad2skill {

// Runs fn(i) for every i in [0, n) on up to `threads` threads (0: one per hardware thread; the
// calling thread is one of them), items handed out in index order. Returns when all are done.
// When items throw, the exception of the lowest such index is rethrown, the same one however
// the items fell to the threads; the items after a throw still run.
void ParallelFor(std::size_t n, int threads, const std::function<void(std::size_t)>& fn);

}  // namespace cad2skill
