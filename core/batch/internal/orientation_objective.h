// The orientation objective G(Q*) = D(Q*) + beta E(Q*) of eq. (23), terms (21), (18-19), its
// exact Riemannian gradient over right perturbations x_j exp(w_j) and the Gauss-Newton matrix.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_ORIENTATION_OBJECTIVE_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_ORIENTATION_OBJECTIVE_H_

#include <cstdint>
#include <functional>

#include "absl/types/span.h"
#include "core/batch/internal/objective_terms.h"
#include "core/numerics/internal/banded.h"
#include "core/numerics/internal/timeline.h"
#include "core/numerics/quaternion.h"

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

// Receives instant j's gradient dG/dw_j and its row of the Gauss-Newton matrix 2 J^T J (diag =
// H(j,j), sub1 = H(j,j-1), sub2 = H(j,j-2)) as soon as they are final, for j = 0, 1, ..., m-1 in
// order. Streaming lets the Gauss-Newton solver factor each row on the spot instead of storing
// the matrix and reading it back (the solve is memory-bound otherwise).
class OrientationRowSink {
 public:
  virtual ~OrientationRowSink() = default;
  // row is left zero when wants_normal() is false (the gradient alone is cheaper to sweep).
  virtual void Row(int64_t j, const Vec3& grad, BlockBandRow& row) = 0;
  virtual bool wants_normal() const { return true; }
  // Whether the rows hold the exact Hessian (every second-order term of e . d2e to first order
  // in u, see BchCurvature in the .cc) or Gauss-Newton with the [e]x cross term only. The exact
  // one makes Newton steps converge quadratically near the optimum; where e is large (the raw
  // data: e ~ noise / h^2) its u-linear terms outweigh the data term in smooth directions and
  // can make the rows indefinite, so solvers that start from the data keep the default.
  virtual bool wants_exact_hessian() const { return false; }
  // Polled every 4096 instants; true abandons the sweep (its results are then meaningless).
  // A million-frame sweep takes ~0.2 s, too long to wait for a cancelled call.
  virtual bool Abandon() { return false; }
};

// One sweep over the instants evaluating D(x) = sum_k w_k |log(q_k^-1 x_{j(k)})|^2 (eq. 21 with
// weights) and E(x) = sum_{i=1}^{m-2} |omega'_i|^2, omega'_i the divided difference of the
// relative rotations u_i = log(x_i^-1 x_{i+1}) (eq. 18-19; method.md for non-uniform steps).
// With a sink, also the exact gradient dG(x_j exp(w_j))/dw_j at w = 0 (eq. 24-25) and the
// Gauss-Newton rows, handed over row by row. O(m), no per-instant storage.
ObjectiveTerms SweepOrientation(const OrientationProblem& problem, absl::Span<const double> x,
                                OrientationRowSink* sink);

// The same, storing the gradient (3 per instant) and, if normal is non-empty, the rows. A
// `cancelled` that fires abandons the sweep (the results are then meaningless: poll it again).
ObjectiveTerms LinearizeOrientation(const OrientationProblem& problem, absl::Span<const double> x,
                                    absl::Span<double> grad = {},
                                    absl::Span<BlockBandRow> normal = {},
                                    const std::function<bool()>& cancelled = {});

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_ORIENTATION_OBJECTIVE_H_
