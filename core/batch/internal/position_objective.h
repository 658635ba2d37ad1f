// The position objective F(P*) = D(P*) + alpha E(P*) of eq. (22), its terms (20), (15-16) and
// its gradient: shared by the exact solver, the paper's gradient descent, summaries and tests.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_POSITION_OBJECTIVE_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_POSITION_OBJECTIVE_H_

#include "absl/types/span.h"
#include "core/batch/internal/objective_terms.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {

// A position curve problem. Data is per frame; the unknowns x are per distinct instant
// (3 per instant, x y z), since frames at one instant share one output.
struct PositionProblem {
  const Timeline* timeline = nullptr;
  absl::Span<const double> data;    // 3 per frame, ignored where the weight is 0; empty: D = 0
  absl::Span<const double> weight;  // 1 per frame, or empty for all 1
  double alpha = 0;
};

// D(x) = sum_k w_k |p_k - x_{j(k)}|^2 (eq. 20 with weights) and E(x) = sum_{i=1}^{m-2} |divided
// second difference at i|^2 (eq. 15-16), in one pass. If grad is non-empty it receives dF/dx
// (3 per instant); if gradient_norm is non-null it receives |dF/dx| (no storage needed).
ObjectiveTerms EvaluatePositions(const PositionProblem& problem, absl::Span<const double> x,
                                 absl::Span<double> grad = {}, double* gradient_norm = nullptr);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_POSITION_OBJECTIVE_H_
