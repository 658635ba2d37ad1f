// How an iterative solve ended: shared by the Gauss-Newton and gradient-descent solvers so the
// summary reads both the same way.
#ifndef POSEFAIR_CORE_SOLVER_REPORT_H_
#define POSEFAIR_CORE_SOLVER_REPORT_H_

#include <algorithm>
#include <functional>

#include "absl/status/statusor.h"
#include "core/objective_terms.h"

namespace posefair {

// Stopping rules common to the iterative solvers.
struct SolverControl {
  double tolerance = 1e-10;  // on |grad| relative to |grad| at the start
  int max_iterations = 100;
  std::function<bool()> cancelled;  // optional; polled once per iteration
  // Also stop (converged) once the objective is at or below this; benchmarks use it to run
  // the paper's method "to the same objective" as the exact solver. Default: off.
  double target_objective = -1;
  // When > 0, the gradient rule reads |grad| <= tolerance * gradient_scale: a warm start (the
  // rounds of adaptive_fairing.h) begins with a gradient already near zero, relative to which
  // the tolerance would ask for more than double precision holds.
  double gradient_scale = 0;
  // Also stop (converged) once |grad| <= this: the rounding floor of the gradient, for a warm
  // start whose gradient at the start is already near it (the fixed-lag window on clean data),
  // where no relative rule can be met. Default 0: off.
  double gradient_floor = 0;
};

struct SolverReport {
  int iterations = 0;
  bool converged = false;
  ObjectiveTerms start;  // at the initial guess
  ObjectiveTerms end;    // at the returned point
  double gradient_norm = 0;
  double initial_gradient_norm = 0;
};

// The checks at the top of every iteration, shared by the solvers: true when the gradient rule
// (or the target objective) is met, which sets report.converged, or when the iterations are
// used up; CANCELLED when control.cancelled says so.
inline absl::StatusOr<bool> ShouldStop(const SolverControl& control, SolverReport& report) {
  const double scale =
      control.gradient_scale > 0 ? control.gradient_scale : report.initial_gradient_norm;
  if (report.gradient_norm <= std::max(control.tolerance * scale, control.gradient_floor) ||
      report.end.objective <= control.target_objective) {
    report.converged = true;
    return true;
  }
  if (report.iterations >= control.max_iterations) return true;
  if (control.cancelled && control.cancelled()) {
    return absl::CancelledError("smoothing cancelled");
  }
  return false;
}

}  // namespace posefair

#endif  // POSEFAIR_CORE_SOLVER_REPORT_H_
