// The core's entry point: validate one track, fair its position and orientation curves with
// the chosen method, and write outputs and a summary. Everything above core calls this.
#ifndef POSEFAIR_CORE_BATCH_SMOOTHER_H_
#define POSEFAIR_CORE_BATCH_SMOOTHER_H_

#include "absl/status/statusor.h"
#include "core/batch/options.h"
#include "core/batch/summary.h"
#include "core/batch/track.h"

namespace posefair {

// Smooths `track` into `out` (same frame count, same order; frames at one time get one value).
// Errors: InvalidArgument for bad input or options (frame index and field named);
// Cancelled when options.cancelled fires. Tracks with fewer than 3 distinct times have no
// energy term: D alone is minimised (a frame alone at its time comes back unchanged, frames
// sharing one get their mean, missing frames their nearest observed value; quaternions
// normalised and signed per output_sign).
absl::StatusOr<TrackSummary> SmoothTrack(const TrackView& track, const SmoothingOptions& options,
                                         const TrackOutput& out);

// The rules SmoothTrack holds an observed frame's pose to: values finite, positions within
// reach of double precision, quaternions of unit norm to 1e-3. OK, or the InvalidArgument
// SmoothTrack would return for frame `index` (position: 3 values or null; orientation: w, x, y,
// z or null). For callers that take such frames as missing instead.
absl::Status ValidateFramePose(size_t index, const double* position, const double* orientation);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_SMOOTHER_H_
