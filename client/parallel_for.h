// Splits [0, n) into one contiguous range per core and runs `body(begin, end)` on each, the
// last on the calling thread: the file formats' parse, convert and write loops use both cores.
#ifndef POSEFAIR_CLIENT_PARALLEL_FOR_H_
#define POSEFAIR_CLIENT_PARALLEL_FOR_H_

#include <algorithm>
#include <cstdint>
#include <thread>
#include <vector>

namespace posefair {

// The number of ranges ParallelFor cuts n items into: one per core, none shorter than `grain`
// items (but at least one range).
inline int64_t ParallelParts(int64_t n, int64_t grain = 4096) {
  const int64_t cores = std::max<int64_t>(1, std::thread::hardware_concurrency());
  return std::clamp<int64_t>(n / std::max<int64_t>(grain, 1), 1, cores);
}

// Runs `body(part, begin, end)` for part = 0 .. ParallelParts(n, grain) - 1, the ranges
// consecutive and in part order. `body` must be safe to run on disjoint ranges at once.
template <typename Body>
void ParallelForParts(int64_t n, Body body, int64_t grain = 4096) {
  const int64_t parts = ParallelParts(n, grain);
  std::vector<std::thread> threads;
  for (int64_t p = 0; p + 1 < parts; ++p) {
    threads.emplace_back([&body, p, n, parts] { body(p, n * p / parts, n * (p + 1) / parts); });
  }
  body(parts - 1, n * (parts - 1) / parts, n);
  for (std::thread& t : threads) t.join();
}

// The same when the body needs only its range: `body(begin, end)`.
template <typename Body>
void ParallelFor(int64_t n, Body body, int64_t grain = 4096) {
  ParallelForParts(n, [&body](int64_t, int64_t begin, int64_t end) { body(begin, end); }, grain);
}

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_PARALLEL_FOR_H_
