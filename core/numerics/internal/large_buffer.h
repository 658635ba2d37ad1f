// Per-instant scratch for the solvers (uninitialised arrays, and an allocator for growing ones).
// Large ones are asked for in huge pages: a million-frame solve touches ~270 MB, and 4 KiB page
// faults cost as much as the math.
#ifndef POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_
#define POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_

#include <cstddef>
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

// An allocator that asks for huge pages for large arrays (see LargeBuffer), for per-instant
// std::vectors that grow by push_back.
template <typename T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}  // NOLINT: allocators convert implicitly

  T* allocate(size_t n) {
    const size_t bytes = n * sizeof(T);
    if (bytes < kHugePageThreshold) return static_cast<T*>(::operator new(bytes));
    void* p = ::operator new(bytes, std::align_val_t(kHugePageBytes));
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, bytes / kHugePageBytes * kHugePageBytes, MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t n) {
    if (n * sizeof(T) < kHugePageThreshold) {
      ::operator delete(p);
    } else {
      ::operator delete(p, std::align_val_t(kHugePageBytes));
    }
  }
  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
  template <typename U>
  bool operator!=(const HugePageAllocator<U>&) const { return false; }
};

// Owns `size` default-initialised (for trivial and Eigen types: uninitialised) elements.
template <typename T>
class LargeBuffer {
 public:
  explicit LargeBuffer(size_t size) : size_(size) {
    const size_t bytes = size * sizeof(T);
    // Aligned to a huge page when large, so the kernel can back it with them.
    alignment_ = bytes >= kHugePageThreshold ? kHugePageBytes : alignof(std::max_align_t);
    data_ = static_cast<T*>(::operator new(bytes > 0 ? bytes : 1, std::align_val_t(alignment_)));
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (alignment_ == kHugePageBytes) {
      madvise(data_, bytes / kHugePageBytes * kHugePageBytes, MADV_HUGEPAGE);
    }
#endif
    for (size_t i = 0; i < size; ++i) new (data_ + i) T;  // no-op for the types used here
  }
  ~LargeBuffer() { ::operator delete(data_, std::align_val_t(alignment_)); }
  LargeBuffer(const LargeBuffer&) = delete;
  LargeBuffer& operator=(const LargeBuffer&) = delete;

  absl::Span<T> span() { return absl::Span<T>(data_, size_); }

 private:
  static_assert(std::is_trivially_destructible_v<T>, "no destructors are run");
  T* data_ = nullptr;
  size_t size_;
  size_t alignment_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_
