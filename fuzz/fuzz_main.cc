// libFuzzer entry point of one target; CAD2SKILL_FUZZ_TARGET names it (fuzz/CMakeLists.txt).
#include <cstddef>
#include <cstdint>

#include "fuzz/targets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cad2skill::fuzz::Run(CAD2SKILL_FUZZ_TARGET, data, size);
  return 0;
}
