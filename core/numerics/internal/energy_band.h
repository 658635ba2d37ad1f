// The band W + alpha D2^T D2 of eq. (22), where D2 holds the divided second differences of the
// timeline: positions solve with it, and orientations use it (per axis) as a cheap model of H.
#ifndef POSEFAIR_CORE_NUMERICS_INTERNAL_ENERGY_BAND_H_
#define POSEFAIR_CORE_NUMERICS_INTERNAL_ENERGY_BAND_H_

#include <vector>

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

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_ENERGY_BAND_H_
