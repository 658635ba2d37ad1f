// Resolves a curve's weight: named weight > named cutoff > default cutoff (options.h).
#include "core/batch/internal/smoothing_weight.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/batch/options.h"
#include "core/numerics/cutoff.h"

namespace posefair {

absl::StatusOr<double> ResolveSmoothingWeight(const std::optional<double>& weight,
                                              const std::optional<double>& cutoff_hz, double h,
                                              const char* cutoff_name) {
  if (weight) return *weight;
  if (!(h > 0)) return 0.0;  // fewer than two instants: no energy term to weigh
  const double nyquist = 0.5 / h;
  if (cutoff_hz) {
    if (*cutoff_hz >= nyquist) {
      return absl::InvalidArgumentError(absl::StrCat(
          "option ", cutoff_name, ": ", *cutoff_hz, " Hz is at or above the Nyquist frequency ",
          nyquist, " Hz of this track (median step ", h, " s)"));
    }
    return WeightFromCutoff(*cutoff_hz, h);
  }
  return WeightFromCutoff(std::min(kDefaultCutoffHz, nyquist / 2), h);
}

}  // namespace posefair
