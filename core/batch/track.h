// Views of one track's packed columns, in and out: what core sees of a request (no copies; the
// server maps protobuf arrays, the CLI its parsed file).
#ifndef POSEFAIR_CORE_BATCH_TRACK_H_
#define POSEFAIR_CORE_BATCH_TRACK_H_

#include <cstdint>

#include "absl/types/span.h"

namespace posefair {

struct TrackView {
  absl::Span<const double> time;         // seconds, one per frame, non-decreasing
  absl::Span<const double> position;     // x, y, z per frame, or empty
  absl::Span<const double> orientation;  // w, x, y, z per frame (scalar first), or empty
  absl::Span<const double> weight;       // one per frame (>= 0, 0 = missing), or empty (all 1)
  // One per frame, or empty (none): a frame with pinned[k] != 0 is a hard constraint, its
  // instant held exactly at the frame's value (the first pinned frame's, when an instant has
  // several). A pinned frame must be observed (weight > 0).
  absl::Span<const uint8_t> pinned;

  size_t frames() const { return time.size(); }
};

// Caller-owned output columns, sized like the input's (empty where the input's is empty).
// They must not overlap the input.
struct TrackOutput {
  absl::Span<double> position;
  absl::Span<double> orientation;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_TRACK_H_
