// glibc mallopt settings behind RetainFreedHeap.
#include "server/heap_retention.h"

#include <algorithm>
#include <climits>
#include <thread>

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
  // Each arena keeps up to `trim` free bytes, and glibc opens up to 8 per core as new threads
  // arrive: under a long load gRPC's changing handler threads kept touching fresh arenas and
  // the resident set crept up for minutes. One arena per core holds it at its warm-up level.
  const int arenas = static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
  return mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1 && mallopt(M_TRIM_THRESHOLD, trim) == 1 &&
         mallopt(M_ARENA_MAX, arenas) == 1;
#else
  (void)retained_bytes;
  return false;
#endif
}

}  // namespace posefair
