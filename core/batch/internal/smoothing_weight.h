// The smoothing weight one curve is solved with, from what its options name: a weight, a
// cutoff, or neither (the default cutoff). Shared by batch tracks and live streams.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_SMOOTHING_WEIGHT_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_SMOOTHING_WEIGHT_H_

#include <optional>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace posefair {

// The weight to use for one curve given the options: an explicit weight, else the cutoff, else
// the default cutoff (kDefaultCutoffHz, at most a quarter of the sampling rate). h is the
// median step. A cutoff at or above Nyquist is InvalidArgument naming `cutoff_name`.
absl::StatusOr<double> ResolveSmoothingWeight(const std::optional<double>& weight,
                                              const std::optional<double>& cutoff_hz, double h,
                                              const char* cutoff_name);

// The strongest smoothing solved: weight / (h^4 x typical frame weight), the dimensionless
// strength of the band system W + weight D2^T D2. Its condition number grows like 16 x the
// strength, and past ~1e14 the banded LDL^T of a long track loses its positive pivots to
// rounding; 1e12 leaves a margin (at 1 kHz it is a cutoff of ~0.16 Hz).
inline constexpr double kMaxStrength = 1e12;

// InvalidArgument naming `option` when `weight` is stronger than kMaxStrength at median step
// h for frames of weight `typical_weight` (their mean positive weight), with the lowest cutoff
// that is not. OK for h <= 0 (nothing to weigh).
absl::Status CheckStrength(double weight, double h, double typical_weight, const char* option);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_SMOOTHING_WEIGHT_H_
