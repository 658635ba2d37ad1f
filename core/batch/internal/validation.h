// Every input rule in one place: tracks and options are checked here before any solver runs,
// and errors are InvalidArgument naming the frame index and the field.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_VALIDATION_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_VALIDATION_H_

#include <cstddef>
#include <optional>

#include "absl/status/status.h"
#include "core/batch/options.h"
#include "core/batch/track.h"

namespace posefair {

// Quaternions whose norm is within this of 1 are accepted (and renormalised on output); beyond
// it the input is more likely a bug than rounding, so it is refused.
inline constexpr double kQuaternionNormTolerance = 1e-3;

// The largest |coordinate| of a position: beyond it squares, divided differences and the
// energy's sums leave double precision for ordinary steps (positions of 1e300 overflow).
// UTM coordinates (1e7 m) are far inside; so is any physical length in metres.
inline constexpr double kMaxCoordinate = 1e100;

// Column lengths agree; times finite and non-decreasing; weights finite and >= 0; positions
// and quaternions finite and quaternions of unit norm (within tolerance) wherever the weight is
// positive (weight-0 frames may hold anything, NaN included: they are missing); positions
// within kMaxCoordinate.
absl::Status ValidateTrack(const TrackView& track);

// The per-frame rules of ValidateTrack for frame `index` (its number in the message): time
// finite and not before previous_time, weight, and where the weight is positive the position
// (3 values, or nullptr when the track has none) and orientation (w, x, y, z, or nullptr).
// Streams check each frame as it arrives with it.
absl::Status ValidateFrame(size_t index, double time, std::optional<double> previous_time,
                           double weight, const double* position, const double* orientation);

// Weights and cutoffs finite and >= 0 (cutoffs > 0), not both a weight and a cutoff for one
// curve, tolerance >= 0, max_iterations >= 0. Nyquist limits need the track's steps and are
// checked where cutoffs are resolved (cutoff.h).
absl::Status ValidateOptions(const SmoothingOptions& options);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_VALIDATION_H_
