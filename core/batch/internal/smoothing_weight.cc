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

absl::Status CheckStrength(double weight, double h, double typical_weight, const char* option) {
  if (!(h > 0) || weight == 0) return absl::OkStatus();
  const double h4 = h * h * h * h;
  const double strength = weight / (h4 * typical_weight);
  if (strength <= kMaxStrength) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(
      "option ", option, ": smoothing weight ", weight,
      " s^4 is a strength weight/(h^4 w) = ", strength, " at this track's median step ", h,
      " s and mean frame weight ", typical_weight, ", beyond ", kMaxStrength,
      ", the strongest double precision resolves; the lowest cutoff "
      "here is ",
      CutoffFromWeight(kMaxStrength * h4 * typical_weight, h), " Hz"));
}

}  // namespace posefair
