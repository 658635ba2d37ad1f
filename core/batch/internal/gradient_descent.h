// The paper's method, kept as the reference: gradient descent P <- P - l grad F and
// Q <- Q exp(-l grad G), eq. (24-25), with Armijo backtracking so each step lowers the objective.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_GRADIENT_DESCENT_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_GRADIENT_DESCENT_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/batch/internal/position_objective.h"
#include "core/batch/internal/solver_report.h"

namespace posefair {

// x: 3 per instant, the start on entry. fixed as in SolvePositionsExact.
absl::StatusOr<SolverReport> DescendPositions(const PositionProblem& problem,
                                              absl::Span<const uint8_t> fixed,
                                              const SolverControl& control, absl::Span<double> x);

// x: 4 per instant, unit, the start on entry.
absl::StatusOr<SolverReport> DescendOrientations(const OrientationProblem& problem,
                                                 absl::Span<const uint8_t> fixed,
                                                 const SolverControl& control,
                                                 absl::Span<double> x);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_GRADIENT_DESCENT_H_
