// Where a track is split for max_gap_seconds: runs of instants smoothed on their own, and the
// instants inside gaps too long to bridge, each with the piece end whose value it takes.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_GAPS_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_GAPS_H_

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "absl/types/span.h"
#include "core/batch/options.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {

struct TrackPieces {
  // Instants [begin, end) of each piece, in order; each holds at least one observed instant.
  std::vector<std::pair<int64_t, int64_t>> pieces;
  // (instant, source instant) for every instant outside the pieces: the source is the nearer
  // (in time) observed end of the neighbouring pieces.
  std::vector<std::pair<int64_t, int64_t>> held;
};

// The longest run without an observed frame that the energy still bridges: as asked, else in
// the default mode long against the track's own rhythm (options.h, from its median step), else
// unbounded. One rule for batch and streams.
std::optional<double> MaxGap(const SmoothingOptions& o, double median_step);

// A gap is the time between successive observed instants (a frame of positive weight), or
// between the track's first or last instant and the nearest observed one. Gaps longer than
// max_gap split the track; missing instants in shorter gaps stay in their piece to be filled.
// A piece left with a single observed instant keeps only it (its missing instants are held).
// Without observed instants: one piece, the whole track (the smoother refuses it).
TrackPieces SplitAtGaps(const Timeline& timeline, absl::Span<const double> weight, double max_gap);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_GAPS_H_
