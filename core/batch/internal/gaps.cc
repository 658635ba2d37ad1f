// Splitting instants at long runs without an observed frame.
#include "core/batch/internal/gaps.h"

#include <algorithm>

#include "core/batch/internal/initial_guess.h"

namespace posefair {

std::optional<double> MaxGap(const SmoothingOptions& o, double median_step) {
  if (o.max_gap_seconds) return o.max_gap_seconds;
  if (NamesAWeight(o)) return std::nullopt;
  return std::max(kDefaultMaxGapSeconds, kDefaultMaxGapSteps * median_step);
}

TrackPieces SplitAtGaps(const Timeline& tl, absl::Span<const double> weight, double max_gap) {
  TrackPieces out;
  const int64_t m = tl.size();
  const std::vector<uint8_t> observed = ObservedInstants(tl, weight);
  std::vector<int64_t> seen;
  for (int64_t j = 0; j < m; ++j) {
    if (observed[j]) seen.push_back(j);
  }
  if (seen.empty()) {
    out.pieces.push_back({0, m});
    return out;
  }
  auto t = [&tl](int64_t j) { return tl.instants()[j]; };
  auto hold = [&out](int64_t begin, int64_t end, int64_t source) {
    for (int64_t j = begin; j < end; ++j) out.held.push_back({j, source});
  };
  // Pieces as runs of observed instants with gaps <= max_gap, then extended by the missing
  // instants they may fill.
  std::vector<std::pair<int64_t, int64_t>> runs;  // first and last observed instant
  runs.push_back({seen[0], seen[0]});
  for (size_t i = 1; i < seen.size(); ++i) {
    if (t(seen[i]) - t(seen[i - 1]) > max_gap) {
      runs.push_back({seen[i], seen[i]});
    } else {
      runs.back().second = seen[i];
    }
  }
  const bool lead_bridged = t(seen.front()) - t(0) <= max_gap;
  const bool tail_bridged = t(m - 1) - t(seen.back()) <= max_gap;
  for (size_t r = 0; r < runs.size(); ++r) {
    int64_t begin = runs[r].first, end = runs[r].second + 1;
    const bool single = begin + 1 == end;
    if (r == 0) {
      if (lead_bridged && !single) {
        begin = 0;
      } else {
        hold(0, begin, begin);
      }
    } else {
      // The gap after the previous run: its first half goes to the previous end.
      const int64_t left = runs[r - 1].second;
      for (int64_t j = left + 1; j < begin; ++j) {
        out.held.push_back({j, t(j) - t(left) <= t(begin) - t(j) ? left : begin});
      }
    }
    if (r + 1 == runs.size()) {
      if (tail_bridged && !single) {
        end = m;
      } else {
        hold(end, m, end - 1);
      }
    }
    out.pieces.push_back({begin, end});
  }
  return out;
}

}  // namespace posefair
