// Dispatch to the exact solvers or the paper's descent, and the zero-weight limits.
#include "core/batch/internal/curve_fairing.h"

#include <cmath>
#include <vector>

#include "core/batch/internal/gradient_descent.h"
#include "core/batch/internal/initial_guess.h"
#include "core/batch/internal/orientation_fairing.h"
#include "core/batch/internal/position_fairing.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

double Norm(absl::Span<const double> v) {
  double s = 0;
  for (double e : v) s += e * e;
  return std::sqrt(s);
}

// Fixed or observed instants, as one mask.
std::vector<uint8_t> Union(absl::Span<const uint8_t> fixed, std::vector<uint8_t> observed) {
  for (size_t j = 0; j < fixed.size(); ++j) observed[j] |= fixed[j];
  return observed;
}

}  // namespace

absl::StatusOr<SolverReport> FairPositionInstants(const PositionProblem& problem,
                                                  absl::Span<const uint8_t> fixed, Method method,
                                                  const SolverControl& control,
                                                  absl::Span<double> x) {
  if (method == Method::kGradientDescent) return DescendPositions(problem, fixed, control, x);
  SolverReport r;
  r.start = EvaluatePositions(problem, x);
  RETURN_IF_ERROR(SolvePositionsExact(problem, fixed, x));
  r.end = EvaluatePositions(problem, x, {}, &r.gradient_norm);
  r.iterations = 1;
  Terminate(r, TerminationType::kConvergence, "direct solve of eq. (22): the band factored");
  return r;
}

absl::StatusOr<SolverReport> FairOrientationInstants(const OrientationProblem& problem,
                                                     absl::Span<const uint8_t> fixed, Method method,
                                                     const SolverControl& control,
                                                     absl::Span<double> x) {
  if (problem.beta > 0) {
    return method == Method::kExact ? SolveOrientationsExact(problem, fixed, control, x)
                                    : DescendOrientations(problem, fixed, control, x);
  }
  // beta = 0: observed instants are their own data (or the mean of their frames) and only
  // missing instants move, minimising the energy between them.
  const Timeline& tl = *problem.timeline;
  SolverReport report;
  report.start = LinearizeOrientation(problem, x);
  const std::vector<uint8_t> observed = ObservedInstants(tl, problem.weight);
  const std::vector<uint8_t> held = Union(fixed, observed);
  if (tl.has_repeated_times()) {
    // First the per-instant means: D alone, missing and fixed instants held still.
    std::vector<uint8_t> still(held.size());
    for (size_t j = 0; j < held.size(); ++j)
      still[j] = !observed[j] || (!fixed.empty() && fixed[j]);
    absl::StatusOr<SolverReport> r = SolveOrientationsExact(problem, still, control, x);
    if (!r.ok()) return r.status();
  }
  const OrientationProblem fill{&tl, {}, {}, 1.0};
  absl::StatusOr<SolverReport> r = method == Method::kExact
                                       ? SolveOrientationsExact(fill, held, control, x)
                                       : DescendOrientations(fill, held, control, x);
  if (!r.ok()) return r.status();
  report.iterations = r->iterations;
  Terminate(report, r->termination, r->message);
  std::vector<double> grad(3 * tl.size());
  report.end = LinearizeOrientation(problem, x, absl::MakeSpan(grad));
  report.gradient_norm = Norm(grad);
  return report;
}

}  // namespace posefair
