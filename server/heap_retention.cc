// glibc mallopt settings behind RetainFreedHeap.
#include "server/heap_retention.h"

#include <algorithm>
#include <climits>
#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace posefair {

bool RetainFreedHeap(size_t retained_bytes, size_t mapped_bytes) {
#if defined(__GLIBC__)
  if (retained_bytes == 0) return true;
  // Above this, allocations are mmapped and unmapped on free (huge-page solver buffers of
  // million-frame tracks); below it they come from arenas (their heaps reach 64 MiB).
  const int mmap_threshold = static_cast<int>(std::min<size_t>(mapped_bytes, INT_MAX));
  const int trim = static_cast<int>(std::min<size_t>(retained_bytes, INT_MAX));
  // Each arena retains up to `trim` free bytes, and glibc opens up to 8 arenas per core as
  // threads come: the resident set then climbs for minutes as arena after arena fills (+6% over
  // minutes 2-4 of a soak). Half of glibc's count fills sooner and retains half as much; one
  // arena per core made handlers queue on the arena locks instead.
  const int arenas = 4 * static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return mallopt(M_MMAP_THRESHOLD, mmap_threshold) == 1 && mallopt(M_TRIM_THRESHOLD, trim) == 1 &&
         mallopt(M_ARENA_MAX, arenas) == 1;
#else
  (void)retained_bytes;
  (void)mapped_bytes;
  return false;
#endif
}

}  // namespace posefair
