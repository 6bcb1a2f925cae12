// Process-wide allocator settings for tensor-heavy stages.
#pragma once

namespace cad2skill {

// Keeps freed memory in the process instead of returning it to the kernel: glibc serves large
// blocks (above a threshold that grows to at most 32 MB) with fresh mmap()s and trims the heap's
// top on every free, so each training batch re-faults every activation buffer page by page.
// Measured on this 2-core machine (bench_train, YOLOv8n at 320, batch 16): 18 -> 36 training
// images/s. Serves every block from the heap and never trims it; the process then holds its
// peak memory until it exits. Without glibc, does nothing. Returns whether it applied.
bool KeepFreedMemory();

}  // namespace cad2skill
