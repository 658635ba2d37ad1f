// How an iterative solve ended: shared by the Gauss-Newton and gradient-descent solvers so the
// summary reads both the same way.
#ifndef POSEFAIR_CORE_SOLVER_REPORT_H_
#define POSEFAIR_CORE_SOLVER_REPORT_H_

#include <functional>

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
};

struct SolverReport {
  int iterations = 0;
  bool converged = false;
  ObjectiveTerms start;  // at the initial guess
  ObjectiveTerms end;    // at the returned point
  double gradient_norm = 0;
  double initial_gradient_norm = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_SOLVER_REPORT_H_
