// glibc mallopt settings behind RetainFreedHeap.
#include "server/heap_retention.h"

#include <algorithm>
#include <climits>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace posefair {

bool RetainFreedHeap(size_t retained_bytes) {
#if defined(__GLIBC__)
  if (retained_bytes == 0) return true;
  // Above this, allocations are mmapped and unmapped on free (huge-page solver buffers of
  // million-frame tracks); below it they come from arenas (their heaps reach 64 MiB).
  constexpr int kMmapThreshold = 32 << 20;
  const int trim = static_cast<int>(std::min<size_t>(retained_bytes, INT_MAX));
  return mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1 && mallopt(M_TRIM_THRESHOLD, trim) == 1;
#else
  (void)retained_bytes;
  return false;
#endif
}

}  // namespace posefair
