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

// How much of the energy's curvature 2 beta e . d2e the normal rows hold beside 2 J^T J. Each
// later kind converges faster near the optimum and is positive definite in fewer places: where
// beta |e| outweighs the data term (the raw data at stiff weights, e ~ noise / h^2; or a chordal
// start's uneven speed on a long turn at a very stiff weight), the [e]x terms make the rows
// indefinite in smooth directions.
enum class OrientationRows {
  // 2 J^T J and the data term's curvature: positive definite whatever e (up to rounding);
  // steps converge linearly at a rate ~|e| h^2.
  kJacobianProduct,
  // Also the BCH cross term beta [e]x on the off-diagonal blocks, the part of the curvature
  // that does not shrink with u: ~|u| times the rate above. The default.
  kGaussNewton,
  // Every second-order term of e . d2e to first order in u (BchCurvature in the .cc): Newton
  // steps, quadratic near the optimum.
  kExact,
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
  // What the rows hold of the energy's second-order part (OrientationRows).
  virtual OrientationRows rows() const { return OrientationRows::kGaussNewton; }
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
