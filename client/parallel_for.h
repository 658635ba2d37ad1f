// Splits [0, n) into one contiguous range per core and runs `body(begin, end)` on each, the
// last on the calling thread: the file formats' parse, convert and write loops use both cores.
#ifndef POSEFAIR_CLIENT_PARALLEL_FOR_H_
#define POSEFAIR_CLIENT_PARALLEL_FOR_H_

#include <algorithm>
#include <cstdint>
#include <thread>
#include <vector>

namespace posefair {

// Ranges shorter than `grain` items are not split further. `body` must be safe to run on
// disjoint ranges at once.
template <typename Body>
void ParallelFor(int64_t n, Body body, int64_t grain = 4096) {
  const int64_t cores = std::max<int64_t>(1, std::thread::hardware_concurrency());
  const int64_t parts = std::clamp<int64_t>(n / std::max<int64_t>(grain, 1), 1, cores);
  std::vector<std::thread> threads;
  for (int64_t p = 0; p + 1 < parts; ++p) {
    threads.emplace_back([&body, p, n, parts] { body(n * p / parts, n * (p + 1) / parts); });
  }
  body(n * (parts - 1) / parts, n);
  for (std::thread& t : threads) t.join();
}

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_PARALLEL_FOR_H_
