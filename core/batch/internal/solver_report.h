// How an iterative solve ended: shared by the Gauss-Newton and gradient-descent solvers so the
// summary reads both the same way.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_SOLVER_REPORT_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_SOLVER_REPORT_H_

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/batch/internal/objective_terms.h"
#include "core/batch/options.h"
#include "core/batch/summary.h"

namespace posefair {

// Stopping rules common to the iterative solvers.
struct SolverControl {
  double tolerance = kDefaultTolerance;  // on |grad| relative to |grad| at the start
  int max_iterations = kDefaultExactIterations;
  std::function<bool()> cancelled;  // optional; polled once per iteration
  // Optional (SmoothingOptions::run_jobs): the adaptive rounds' GCV searches evaluate their
  // grids in two jobs at once (cross_validation.h).
  std::function<void(std::vector<std::function<void()>>)> run_jobs;
  // Also stop (converged) once the objective is at or below this; benchmarks use it to run
  // the paper's method "to the same objective" as the exact solver. Default: off.
  double target_objective = -1;
  // When > 0, the gradient rule reads |grad| <= tolerance * gradient_scale: a warm start (the
  // rounds of adaptive_fairing.h) begins with a gradient already near zero, relative to which
  // the tolerance would ask for more than double precision holds.
  double gradient_scale = 0;
  // Also stop (converged) once |grad| <= this: the rounding floor of the gradient
  // (GradientRoundingFloor), for a start whose gradient is already near it (clean data, a
  // warm fixed-lag window), where no relative rule can be met. Default 0: off.
  double gradient_floor = 0;
};

// The rounding floor of eq. (23)'s gradient over `instants` instants at strength
// weight / h^4 (unit frame weights): 64 eps sqrt(m) (1 + weight / h^4). Measured to scale with
// the strength (1e-13 at 6 Hz and 100 Hz, 1e-11 at 2 Hz, 1e-15 at 33 Hz); 64 is a margin of
// ~6 over the largest seen.
// Under 3 instants there is no energy term: D's floor alone.
inline double GradientRoundingFloor(int64_t instants, double median_step, double weight) {
  const double h4 = median_step * median_step * median_step * median_step;
  const double stiffness = instants >= 3 ? weight / h4 : 0;
  return 64 * std::numeric_limits<double>::epsilon() * std::sqrt(static_cast<double>(instants)) *
         (1 + stiffness);
}

// `control` with its gradient floor raised to that rounding floor, for either orientation
// solver: a clean curve starts with its gradient near it, where no relative rule can be met.
inline SolverControl WithRoundingFloor(const SolverControl& control, int64_t instants,
                                       double median_step, double weight) {
  SolverControl c = control;
  c.gradient_floor =
      std::max(c.gradient_floor, GradientRoundingFloor(instants, median_step, weight));
  return c;
}

// Class invariant: converged == (termination == kConvergence) once a solver has returned it.
struct SolverReport {
  int iterations = 0;
  bool converged = false;
  TerminationType termination = TerminationType::kConvergence;
  std::string message;   // one line, with the numbers that decided
  ObjectiveTerms start;  // at the initial guess
  ObjectiveTerms end;    // at the returned point
  double gradient_norm = 0;
  double initial_gradient_norm = 0;
};

// Records why the solve stopped; keeps the class invariant.
inline void Terminate(SolverReport& report, TerminationType type, std::string message) {
  report.termination = type;
  report.converged = type == TerminationType::kConvergence;
  report.message = std::move(message);
}

// The status a solver returns when control.cancelled fired: CANCELLED, with the iterations done.
inline absl::Status CancelledAfter(const SolverReport& report) {
  return absl::CancelledError(
      absl::StrCat("smoothing cancelled after ", report.iterations, " iterations"));
}

// The checks at the top of every iteration, shared by the solvers: true when the gradient rule
// (or the target objective) is met (kConvergence), or when the iterations are used up
// (kMaxIterations); CANCELLED when control.cancelled says so.
inline absl::StatusOr<bool> ShouldStop(const SolverControl& control, SolverReport& report) {
  const double scale =
      control.gradient_scale > 0 ? control.gradient_scale : report.initial_gradient_norm;
  const double relative = scale > 0 ? report.gradient_norm / scale : 0;
  if (report.gradient_norm <= std::max(control.tolerance * scale, control.gradient_floor) ||
      report.end.objective <= control.target_objective) {
    const bool at_floor = report.gradient_norm > control.tolerance * scale &&
                          report.gradient_norm <= control.gradient_floor;
    Terminate(report, TerminationType::kConvergence,
              at_floor ? absl::StrFormat("gradient %.3g at its rounding floor %.3g after %d "
                                         "iterations (the data are clean to double precision)",
                                         report.gradient_norm, control.gradient_floor,
                                         report.iterations)
                       : absl::StrFormat("relative gradient %.3g <= tolerance %.3g after %d "
                                         "iterations",
                                         relative, control.tolerance, report.iterations));
    return true;
  }
  if (report.iterations >= control.max_iterations) {
    Terminate(report, TerminationType::kMaxIterations,
              absl::StrFormat("%d iterations reached with relative gradient %.3g (tolerance %.3g)",
                              report.iterations, relative, control.tolerance));
    return true;
  }
  if (control.cancelled && control.cancelled()) return CancelledAfter(report);
  return false;
}

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_SOLVER_REPORT_H_
