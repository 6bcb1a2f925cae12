#include "core/memory.h"

#include <cstdlib>  // defines __GLIBC__ where it is glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace cad2skill {

bool KeepFreedMemory() {
#if defined(__GLIBC__)
  bool ok = mallopt(M_MMAP_MAX, 0) == 1;               // no block from its own mmap
  ok = mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1 && ok;  // the heap's top is kept
  ok = mallopt(M_TOP_PAD, 256 << 20) == 1 && ok;       // and grown in 256 MB steps
  return ok;
#else
  return false;
#endif
}

}  // namespace cad2skill
