// Per-instant scratch for the solvers (uninitialised arrays, and an allocator for growing ones).
// Large ones are asked for in huge pages: a million-frame solve touches ~270 MB, and 4 KiB page
// faults cost as much as the math.
#ifndef POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_
#define POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_

#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

#include "absl/types/span.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace posefair {

// Arrays of this many bytes or more are aligned to, and asked for in, 2 MiB huge pages.
inline constexpr size_t kHugePageBytes = size_t{2} << 20;
inline constexpr size_t kHugePageThreshold = size_t{4} << 20;

// `bytes` of storage, aligned to and advised into huge pages from kHugePageThreshold on; freed
// by FreeScratch with the same size.
inline void* AllocateScratch(size_t bytes) {
  if (bytes < kHugePageThreshold) return ::operator new(bytes > 0 ? bytes : 1);
  void* p = ::operator new(bytes, std::align_val_t(kHugePageBytes));
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  madvise(p, bytes / kHugePageBytes * kHugePageBytes, MADV_HUGEPAGE);
#endif
  return p;
}

// Makes the pages of [begin, end) resident and writable now: the kernel zeroes a fresh page on
// its first touch (at 1-2 GB/s here), and done ahead on another thread that work leaves the
// thread that fills the array. Contents are left alone (MADV_POPULATE_WRITE only faults pages
// in), so it may run while another thread writes into the range. A no-op where the kernel
// cannot (before Linux 5.14).
inline void PrefaultPages(const void* begin, const void* end) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  constexpr uintptr_t kPage = 4096;
  const uintptr_t b = reinterpret_cast<uintptr_t>(begin) & ~(kPage - 1);
  const uintptr_t e = (reinterpret_cast<uintptr_t>(end) + kPage - 1) & ~(kPage - 1);
  if (e > b) madvise(reinterpret_cast<void*>(b), e - b, MADV_POPULATE_WRITE);
#else
  (void)begin;
  (void)end;
#endif
}

inline void FreeScratch(void* p, size_t bytes) {
  if (bytes < kHugePageThreshold) {
    ::operator delete(p);
  } else {
    ::operator delete(p, std::align_val_t(kHugePageBytes));
  }
}

// An allocator that asks for huge pages for large arrays (see LargeBuffer), for per-instant
// std::vectors that grow by push_back.
template <typename T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}  // NOLINT: allocators convert implicitly

  T* allocate(size_t n) { return static_cast<T*>(AllocateScratch(n * sizeof(T))); }
  void deallocate(T* p, size_t n) { FreeScratch(p, n * sizeof(T)); }
  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
  template <typename U>
  bool operator!=(const HugePageAllocator<U>&) const { return false; }
};

// Owns `size` default-initialised (for trivial and Eigen types: uninitialised) elements.
template <typename T>
class LargeBuffer {
 public:
  explicit LargeBuffer(size_t size)
      : data_(static_cast<T*>(AllocateScratch(size * sizeof(T)))), size_(size) {
    for (size_t i = 0; i < size; ++i) new (data_ + i) T;  // no-op for the types used here
  }
  ~LargeBuffer() { FreeScratch(data_, size_ * sizeof(T)); }
  LargeBuffer(const LargeBuffer&) = delete;
  LargeBuffer& operator=(const LargeBuffer&) = delete;

  absl::Span<T> span() { return absl::Span<T>(data_, size_); }
  // Elements [first, last) faulted in (PrefaultPages).
  void Prefault(size_t first, size_t last) { PrefaultPages(data_ + first, data_ + last); }

 private:
  static_assert(std::is_trivially_destructible_v<T>, "no destructors are run");
  static_assert(alignof(T) <= alignof(std::max_align_t), "small buffers use plain new");
  T* data_ = nullptr;
  size_t size_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_
