// Uninitialised per-instant scratch arrays for the solvers. Large ones are asked for in huge
// pages: a million-frame solve touches ~270 MB, and 4 KiB page faults cost as much as the math.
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

// Owns `size` default-initialised (for trivial and Eigen types: uninitialised) elements.
template <typename T>
class LargeBuffer {
 public:
  explicit LargeBuffer(size_t size) : size_(size) {
    const size_t bytes = size * sizeof(T);
    // Aligned to a huge page when large, so the kernel can back it with them.
    alignment_ = bytes >= kHugeThreshold ? kHugePage : alignof(std::max_align_t);
    data_ = static_cast<T*>(::operator new(bytes > 0 ? bytes : 1, std::align_val_t(alignment_)));
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (alignment_ == kHugePage) madvise(data_, bytes / kHugePage * kHugePage, MADV_HUGEPAGE);
#endif
    for (size_t i = 0; i < size; ++i) new (data_ + i) T;  // no-op for the types used here
  }
  ~LargeBuffer() { ::operator delete(data_, std::align_val_t(alignment_)); }
  LargeBuffer(const LargeBuffer&) = delete;
  LargeBuffer& operator=(const LargeBuffer&) = delete;

  absl::Span<T> span() { return absl::Span<T>(data_, size_); }

 private:
  static_assert(std::is_trivially_destructible_v<T>, "no destructors are run");
  static constexpr size_t kHugePage = size_t{2} << 20;
  static constexpr size_t kHugeThreshold = size_t{4} << 20;
  T* data_ = nullptr;
  size_t size_;
  size_t alignment_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_LARGE_BUFFER_H_
