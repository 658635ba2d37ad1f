// The exact minimiser of eq. (23): Riemannian Gauss-Newton over right perturbations
// x_j exp(w_j) with Levenberg-Marquardt damping; each iteration one O(m) block-band solve.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_ORIENTATION_FAIRING_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_ORIENTATION_FAIRING_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/batch/internal/solver_report.h"

namespace posefair {

// From this many instants (a 6 MB factor, a ~7 ms first sweep), with control.run_jobs, the
// first sweep's fresh factor and scratch are faulted in by a second job beside it (the sweep
// stays on the calling thread; the result is the same bit for bit); below, the hand-over is
// not worth it.
inline constexpr int64_t kPrefaultInstants = int64_t{1} << 15;

// Improves x (4 per instant, unit quaternions, the start on entry) until the gradient is
// below control.tolerance relative to its start, or max_iterations. Instants with
// fixed[j] != 0 (fixed may be empty) do not move. Every accepted step lowers G (or, within G's
// rounding noise, the gradient); converged is true only when the gradient rule was met.
// CANCELLED when control.cancelled says so. Extra memory: 272 bytes per instant (296 while the
// chordal start's band is held on non-uniform steps).
absl::StatusOr<SolverReport> SolveOrientationsExact(const OrientationProblem& problem,
                                                    absl::Span<const uint8_t> fixed,
                                                    const SolverControl& control,
                                                    absl::Span<double> x);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_ORIENTATION_FAIRING_H_
