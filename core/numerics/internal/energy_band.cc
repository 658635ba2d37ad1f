// Assembly of W + alpha D2^T D2 from the timeline's energy rows, with the uniform shortcut.
#include "core/numerics/internal/energy_band.h"

#include <cmath>
#include <utility>
#include <vector>

namespace posefair {

void AddEnergyBand(const Timeline& tl, double alpha, absl::Span<BandRow> rows) {
  for (int64_t i = 1; i + 1 < tl.size(); ++i) {
    AddEnergyTerm(tl.Difference(i), alpha, rows[i - 1], rows[i], rows[i + 1]);
  }
}

double CommonWeight(const Timeline& tl, absl::Span<const double> weight) {
  if (tl.has_repeated_times()) return 0;
  if (weight.empty()) return 1;
  for (double w : weight) {
    if (w != weight[0]) return 0;
  }
  return weight[0];
}

absl::StatusOr<PentadiagonalFactor> FactorEnergyBand(const Timeline& tl,
                                                     absl::Span<const double> weight,
                                                     double alpha, BandRows storage) {
  return FactorEnergyBandForward<0>(tl, weight, alpha, nullptr, 0, [](int64_t, double*) {},
                                    std::move(storage));
}

}  // namespace posefair
