// The smoothing weight one curve is solved with, from what its options name: a weight, a
// cutoff, or neither (the default cutoff). Shared by batch tracks and live streams.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_SMOOTHING_WEIGHT_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_SMOOTHING_WEIGHT_H_

#include <optional>

#include "absl/status/statusor.h"

namespace posefair {

// The weight to use for one curve given the options: an explicit weight, else the cutoff, else
// the default cutoff (kDefaultCutoffHz, at most a quarter of the sampling rate). h is the
// median step. A cutoff at or above Nyquist is InvalidArgument naming `cutoff_name`.
absl::StatusOr<double> ResolveSmoothingWeight(const std::optional<double>& weight,
                                              const std::optional<double>& cutoff_hz, double h,
                                              const char* cutoff_name);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_SMOOTHING_WEIGHT_H_
