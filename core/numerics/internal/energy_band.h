// The band W + alpha D2^T D2 of eq. (22), where D2 holds the divided second differences of the
// timeline: positions solve with it, and orientations use it (per axis) as a cheap model of H.
#ifndef POSEFAIR_CORE_NUMERICS_INTERNAL_ENERGY_BAND_H_
#define POSEFAIR_CORE_NUMERICS_INTERNAL_ENERGY_BAND_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "absl/base/attributes.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/numerics/internal/banded.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {

// The six entries alpha times energy term s adds to the band: aa to H(i-1,i-1), bb to H(i,i),
// cc to H(i+1,i+1), ab to H(i,i-1), bc to H(i+1,i) and ac to H(i+1,i-1).
struct EnergyProducts {
  double aa = 0, bb = 0, cc = 0, ab = 0, bc = 0, ac = 0;
};

inline EnergyProducts ProductsOf(const SecondDifference& s, double alpha) {
  return {alpha * s.a * s.a, alpha * s.b * s.b, alpha * s.c * s.c,
          alpha * s.a * s.b, alpha * s.b * s.c, alpha * s.a * s.c};
}

// Adds alpha times energy term s (instants i-1, i, i+1) to their rows.
inline void AddEnergyTerm(const SecondDifference& s, double alpha, BandRow& before, BandRow& at,
                          BandRow& after) {
  const EnergyProducts p = ProductsOf(s, alpha);
  before.diag += p.aa;
  at.diag += p.bb;
  after.diag += p.cc;
  at.sub1 += p.ab;
  after.sub1 += p.bc;
  after.sub2 += p.ac;
}

// Adds alpha * D2^T D2 to rows (one per instant).
void AddEnergyBand(const Timeline& timeline, double alpha, absl::Span<BandRow> rows);

// The weight every instant carries when each instant is one frame and all weights agree (1 for
// no weights): the case the Toeplitz shortcut serves. 0 otherwise.
double CommonWeight(const Timeline& timeline, absl::Span<const double> weight);

// LDL^T of W + alpha D2^T D2 with W_j the total weight of instant j's frames; O(1) memory when
// the timeline is uniform and the weight common, O(m) otherwise.
// `storage` lends its capacity to the factor (PentadiagonalFactor::ReleaseStorage).
absl::StatusOr<PentadiagonalFactor> FactorEnergyBand(const Timeline& timeline,
                                                     absl::Span<const double> weight, double alpha,
                                                     BandRows storage = {});

// FactorEnergyBand fused with the forward pass of a solve with K right-hand sides: as row j is
// factored, rhs(j, b_j) writes row j of B (K values at b + j * stride) and L y_j = b_j is solved
// on it, so a long band is read once, by the backward pass. Finish the solve with the factor's
// BackSubstitute<K>(b, stride, on_row). On error b is left partly written.
//
// Example:
//   absl::StatusOr<PentadiagonalFactor> f = FactorEnergyBandForward<3>(
//       timeline, {}, alpha, x.data(), 3, [&](int64_t j, double* b) { CopyRow(p, j, b); });
//   if (f.ok()) f->BackSubstitute<3>(x.data(), 3, [](int64_t, const double*, double) {});
template <int K, typename Rhs>
absl::StatusOr<PentadiagonalFactor> FactorEnergyBandForward(const Timeline& timeline,
                                                            absl::Span<const double> weight,
                                                            double alpha, double* b,
                                                            int64_t stride, Rhs rhs,
                                                            BandRows storage = {});

// Implementation details below.

namespace energy_band_internal {

// The general case (any steps and weights), with instant_weight(j) = W_j: row j is assembled
// from energy terms j-1, j and j+1 (the same sums, in the same order, as AddEnergyBand) and
// factored at once, so the band is written once and never re-read; then forward(j, row) sees
// the factored row. A template so that the common cases (one frame an instant, with or without
// weights) compile to a loop without branches; never inlined, so that each loop gets the
// registers of a function of its own (inlined side by side, the chain's state went through the
// stack: 11.3 -> 6.4 ns a row on jittered steps).
template <typename InstantWeight, typename Forward>
ABSL_ATTRIBUTE_NOINLINE absl::StatusOr<PentadiagonalFactor> FactorGeneralBand(
    const Timeline& tl, double alpha, InstantWeight instant_weight, Forward forward,
    BandRows rows) {
  const int64_t m = tl.size();
  rows.clear();
  rows.reserve(m);
  auto term = [&tl, m, alpha](int64_t i) {
    return i >= 1 && i + 1 < m ? ProductsOf(tl.Difference(i), alpha) : EnergyProducts{};
  };
  BandRow prev1, prev2;  // factored rows j-1 and j-2
  EnergyProducts prev = term(-1), here = term(0), next = term(1);  // terms j-1, j, j+1
  // Row j's weight and its share of terms j-1, j and j+1, summed in the order AddEnergyTerm
  // adds them.
  auto assemble = [&](int64_t j) {
    BandRow r;
    r.diag = instant_weight(j) + prev.cc + here.bb + next.aa;
    r.sub1 = prev.bc + here.ab;
    r.sub2 = prev.ac;
    return r;
  };
  // Hands on and stores factored row j, and moves on to row j + 1.
  auto advance = [&](int64_t j, const BandRow& r) {
    forward(j, r);
    rows.push_back(r);
    prev2 = prev1;
    prev1 = r;
    prev = here;
    here = next;
    next = term(j + 2);
  };
  // The two previous rows ride in registers: re-reading them from `rows` right after the store
  // would put a store-forwarding delay on the factor's dependency chain. Rows 0 and 1, which
  // lack them, are peeled off so that the loop hands FactorBandRow fixed addresses.
  int64_t j = 0;
  for (; j < std::min<int64_t>(m, 2); ++j) {
    BandRow r = assemble(j);
    const double d = FactorBandRow(r, j == 1 ? &prev1 : nullptr, nullptr);
    if (!(d > 0) || !std::isfinite(d)) return PentadiagonalFactor::NotPositiveDefinite(j, d);
    advance(j, r);
  }
  for (; j < m; ++j) {
    BandRow r = assemble(j);
    const double d = FactorBandRow(r, &prev1, &prev2);
    if (!(d > 0) || !std::isfinite(d)) return PentadiagonalFactor::NotPositiveDefinite(j, d);
    advance(j, r);
  }
  return PentadiagonalFactor::FromFactoredRows(std::move(rows));
}

// Forward substitution on each row as FactorGeneralBand makes it (nothing for K = 0).
template <int K, typename Rhs>
struct ForwardOnFactoredRows {
  double* b;
  int64_t stride;
  Rhs rhs;
  ForwardSubstitution<(K > 0 ? K : 1)> state;

  void operator()(int64_t j, const BandRow& r) {
    if constexpr (K > 0) {
      double* y = b + j * stride;
      rhs(j, y);
      state.Row(r, y);
    }
  }
};

}  // namespace energy_band_internal

template <int K, typename Rhs>
absl::StatusOr<PentadiagonalFactor> FactorEnergyBandForward(const Timeline& tl,
                                                            absl::Span<const double> weight,
                                                            double alpha, double* b,
                                                            int64_t stride, Rhs rhs,
                                                            BandRows storage) {
  using energy_band_internal::FactorGeneralBand;
  // (Below 3 instants there is no energy term, and one instant has no step to scale by.)
  if (const double w = CommonWeight(tl, weight); tl.uniform() && w > 0 && tl.size() >= 3) {
    const double h = tl.UniformStep();
    PentadiagonalFactor f = PentadiagonalFactor::FactorUniform(
        tl.size(), w, alpha / (h * h * h * h), std::move(storage));
    f.ForwardSubstitute<K>(b, stride, rhs);
    return f;
  }
  energy_band_internal::ForwardOnFactoredRows<K, Rhs> forward{b, stride, rhs, {}};
  // W_j, the total weight of instant j's frames (0 + w for one frame: the same double).
  if (!tl.has_repeated_times()) {
    if (weight.empty()) {
      return FactorGeneralBand(tl, alpha, [](int64_t) { return 1.0; }, forward,
                               std::move(storage));
    }
    return FactorGeneralBand(tl, alpha, [weight](int64_t j) { return weight[j]; }, forward,
                             std::move(storage));
  }
  auto frames_weight = [&tl, weight](int64_t j) {
    double total = 0;
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      total += weight.empty() ? 1.0 : weight[k];
    }
    return total;
  };
  return FactorGeneralBand(tl, alpha, frames_weight, forward, std::move(storage));
}

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_ENERGY_BAND_H_
