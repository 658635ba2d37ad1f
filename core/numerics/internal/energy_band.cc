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
                                                     double alpha,
                                                     BandRows storage) {
  const double w = CommonWeight(tl, weight);
  if (tl.uniform() && w > 0) {
    const double h = tl.UniformStep();
    return PentadiagonalFactor::FactorUniform(tl.size(), w, alpha / (h * h * h * h),
                                              std::move(storage));
  }
  // One pass: row j is assembled from energy terms j-1, j and j+1 (the same sums, in the same
  // order, as AddEnergyBand) and factored at once, so the band is written once and never re-read.
  const int64_t m = tl.size();
  BandRows rows = std::move(storage);
  rows.clear();
  rows.reserve(m);
  auto term = [&tl, m, alpha](int64_t i) {
    return i >= 1 && i + 1 < m ? ProductsOf(tl.Difference(i), alpha) : EnergyProducts{};
  };
  BandRow prev1, prev2;  // factored rows j-1 and j-2
  EnergyProducts prev = term(-1), here = term(0), next = term(1);  // terms j-1, j, j+1
  for (int64_t j = 0; j < m; ++j) {
    BandRow r;
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      r.diag += weight.empty() ? 1.0 : weight[k];
    }
    // Row j's share of terms j-1, j and j+1, summed in the order AddEnergyTerm adds them.
    r.diag = r.diag + prev.cc + here.bb + next.aa;
    r.sub1 = prev.bc + here.ab;
    r.sub2 = prev.ac;
    // The two previous rows ride in registers: re-reading them from `rows` right after the
    // store would put a store-forwarding delay on the factor's dependency chain.
    const double d = FactorBandRow(r, j >= 1 ? &prev1 : nullptr, j >= 2 ? &prev2 : nullptr);
    if (!(d > 0) || !std::isfinite(d)) return PentadiagonalFactor::NotPositiveDefinite(j, d);
    rows.push_back(r);
    prev2 = prev1;
    prev1 = r;
    prev = here;
    here = next;
    next = term(j + 2);
  }
  return PentadiagonalFactor::FromFactoredRows(std::move(rows));
}

}  // namespace posefair
