// Assembly of W + alpha D2^T D2 from the timeline's energy rows, with the uniform shortcut.
#include "core/numerics/internal/energy_band.h"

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
                                                     double alpha) {
  const double w = CommonWeight(tl, weight);
  if (tl.uniform() && w > 0) {
    const double h = tl.UniformStep();
    return PentadiagonalFactor::FactorUniform(tl.size(), w, alpha / (h * h * h * h));
  }
  std::vector<BandRow> rows(tl.size());
  for (int64_t j = 0; j < tl.size(); ++j) {
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      rows[j].diag += weight.empty() ? 1.0 : weight[k];
    }
  }
  AddEnergyBand(tl, alpha, absl::MakeSpan(rows));
  return PentadiagonalFactor::Factor(std::move(rows));
}

}  // namespace posefair
