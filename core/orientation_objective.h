// The orientation objective G(Q*) = D(Q*) + beta E(Q*) of eq. (23), terms (21), (18-19), its
// exact Riemannian gradient over right perturbations x_j exp(w_j) and the Gauss-Newton matrix.
#ifndef POSEFAIR_CORE_ORIENTATION_OBJECTIVE_H_
#define POSEFAIR_CORE_ORIENTATION_OBJECTIVE_H_

#include "absl/types/span.h"
#include "core/banded.h"
#include "core/timeline.h"

namespace posefair {

// An orientation curve problem. Data is per frame, (w, x, y, z), any non-zero norm (log is
// scale-free, so slightly non-unit input needs no copy to renormalise); the unknowns x are unit
// quaternions per distinct instant, 4 doubles each.
struct OrientationProblem {
  const Timeline* timeline = nullptr;
  absl::Span<const double> data;    // 4 per frame, ignored where the weight is 0; empty: D = 0
  absl::Span<const double> weight;  // 1 per frame, or empty for all 1
  double beta = 0;
};

// D(x) = sum_k w_k |log(q_k^-1 x_{j(k)})|^2, eq. (21) with weights.
double OrientationDistance(const OrientationProblem& problem, absl::Span<const double> x);

// E(x) = sum_{i=1}^{m-2} |omega'_i|^2 with omega'_i the divided difference of the relative
// rotations u_i = log(x_i^-1 x_{i+1}), eq. (18-19) and method.md for non-uniform steps.
double OrientationEnergy(const Timeline& timeline, absl::Span<const double> x);

// Returns G(x). If grad is non-empty, fills it (3 per instant) with the exact gradient
// dG(x_j exp(w_j))/dw_j at w = 0, eq. (24-25). If normal is non-empty (one row per instant), fills
// it with the Gauss-Newton matrix 2 J^T J of the same residuals, block pentadiagonal.
double LinearizeOrientation(const OrientationProblem& problem, absl::Span<const double> x,
                            absl::Span<double> grad, absl::Span<BlockBandRow> normal);

}  // namespace posefair

#endif  // POSEFAIR_CORE_ORIENTATION_OBJECTIVE_H_
