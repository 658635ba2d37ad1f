// One curve's solve over instants, with some instants held fixed as boundary conditions: the
// method switch and the alpha/beta = 0 limits, shared by batch smoothing and fixed-lag streams.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_CURVE_FAIRING_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_CURVE_FAIRING_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/batch/internal/position_objective.h"
#include "core/batch/internal/solver_report.h"
#include "core/batch/options.h"

namespace posefair {

// Minimises eq. (22) over the instants with fixed[j] == 0 (fixed may be empty); x (3 per
// instant) holds the start on entry (and the fixed values) and the result on return. The
// report's start and end terms are D, E and F there. Needs m >= 3 and the problem determined
// (two observed or fixed instants when some are missing); callers check.
absl::StatusOr<SolverReport> FairPositionInstants(const PositionProblem& problem,
                                                  absl::Span<const uint8_t> fixed, Method method,
                                                  const SolverControl& control,
                                                  absl::Span<double> x);

// The same for eq. (23), x 4 per instant (unit). With beta = 0 observed instants keep their
// data (the mean of their frames) and missing ones take the minimum-energy fill between them
// (the beta -> 0 limit).
absl::StatusOr<SolverReport> FairOrientationInstants(const OrientationProblem& problem,
                                                     absl::Span<const uint8_t> fixed, Method method,
                                                     const SolverControl& control,
                                                     absl::Span<double> x);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_CURVE_FAIRING_H_
