// Keeps freed heap memory mapped for the next call: solver scratch and protobuf arrays of a
// 10k-frame call are megabytes, and glibc otherwise returns them to the kernel after each call.
#ifndef POSEFAIR_SERVER_HEAP_RETENTION_H_
#define POSEFAIR_SERVER_HEAP_RETENTION_H_

#include <cstddef>

namespace posefair {

// Why: gRPC runs handlers on its own threads, so their allocations come from glibc's
// per-thread arenas, whose free top is trimmed (MADV_DONTNEED) once it exceeds the trim
// threshold. The next call then faults every 4 KiB page back in, zeroed: on a 10k-frame
// track ~370 page faults per call, which made a call's solve up to twice as slow as the same
// solve on the main thread. Allocations below `mapped_bytes` are served from the arenas, and up
// to `retained_bytes` of free memory per arena stay mapped; larger ones are mapped apart and
// returned when freed. 0 keeps glibc's defaults. Returns false where the allocator cannot be
// tuned (not glibc).
bool RetainFreedHeap(size_t retained_bytes, size_t mapped_bytes = size_t{32} << 20);

// posefair-server's --retained_heap_mb default, which the service benchmark uses too.
inline constexpr int kDefaultRetainedHeapMb = 64;

}  // namespace posefair

#endif  // POSEFAIR_SERVER_HEAP_RETENTION_H_
