// One Armijo gradient-descent loop serves both curves; they differ only in how a step is
// applied (a vector sum, or right multiplication by exp on the sphere) and in the objective.
#include "core/batch/internal/gradient_descent.h"

#include <cmath>
#include <vector>

#include "absl/strings/str_format.h"
#include "core/numerics/quaternion.h"

namespace posefair {
namespace {

// Sufficient-decrease constant c in F(x - l g) <= F - c l |g|^2. With c = 1/2 the accepted
// steps are at most the exact line-search step on a quadratic, so no mode is left oscillating
// at the edge of stability (with small c and step growth, steps creep towards 2/L and the
// stiffest modes stop converging).
constexpr double kArmijo = 0.5;
constexpr double kShrink = 0.5;     // backtracking factor
constexpr double kGrow = 2.0;       // next trial step after an accepted one
constexpr int kMaxBacktracks = 60;  // 2^-60: below this no step lowers F at working precision

// evaluate(x, grad) returns the objective's terms at x and fills grad; retract(x0, grad, l, x) sets
// x = x0 moved by -l grad. dim is the per-instant tangent dimension, 3 for both curves.
template <typename Evaluate, typename Retract>
absl::StatusOr<SolverReport> Descend(absl::Span<const uint8_t> fixed, const SolverControl& control,
                                     absl::Span<double> x, int64_t instants, Evaluate evaluate,
                                     Retract retract) {
  std::vector<double> grad(3 * instants), trial_grad(3 * instants);
  std::vector<double> trial(x.size());
  auto pin = [&](std::vector<double>& g) {
    for (int64_t j = 0; j < static_cast<int64_t>(fixed.size()); ++j) {
      if (fixed[j]) g[3 * j] = g[3 * j + 1] = g[3 * j + 2] = 0;
    }
  };
  auto norm2 = [](const std::vector<double>& g) {
    double s = 0;
    for (double e : g) s += e * e;
    return s;
  };
  SolverReport report;
  report.start = report.end = evaluate(x, absl::MakeSpan(grad));
  pin(grad);
  double g2 = norm2(grad);
  report.gradient_norm = report.initial_gradient_norm = std::sqrt(g2);
  // The first trial step: 1 / (largest curvature bound) would need the problem; start at 1
  // and let backtracking find the scale, which later iterations then reuse.
  double step = 1.0;
  while (true) {
    const absl::StatusOr<bool> stop = ShouldStop(control, report);
    if (!stop.ok()) return stop.status();
    if (*stop) break;
    ++report.iterations;
    bool accepted = false;
    for (int b = 0; b < kMaxBacktracks && !accepted; ++b) {
      retract(x, grad, step, absl::MakeSpan(trial));
      const ObjectiveTerms f = evaluate(trial, absl::MakeSpan(trial_grad));
      // An evaluation abandoned for cancellation returns garbage: check before using it.
      if (control.cancelled && control.cancelled()) return CancelledAfter(report);
      // Strictly below: where c l |g|^2 is under F's rounding, an equal F is no decrease, and
      // accepting it would repeat the step until max_iterations (NO_PROGRESS instead).
      if (!(std::isfinite(f.objective) &&
            f.objective < report.end.objective - kArmijo * step * g2)) {
        step *= kShrink;
      } else {
        accepted = true;
        report.end = f;
        std::copy(trial.begin(), trial.end(), x.begin());
        grad.swap(trial_grad);
        pin(grad);
        g2 = norm2(grad);
        report.gradient_norm = std::sqrt(g2);
        step *= kGrow;
      }
    }
    if (!accepted) {
      Terminate(
          report, TerminationType::kNoProgress,
          absl::StrFormat("backtracking found no decrease at working precision after %d "
                          "iterations, relative gradient %.3g",
                          report.iterations, report.gradient_norm / report.initial_gradient_norm));
      break;
    }
  }
  return report;
}

}  // namespace

absl::StatusOr<SolverReport> DescendPositions(const PositionProblem& problem,
                                              absl::Span<const uint8_t> fixed,
                                              const SolverControl& control, absl::Span<double> x) {
  return Descend(
      fixed, control, x, problem.timeline->size(),
      [&](absl::Span<const double> at, absl::Span<double> grad) {
        return EvaluatePositions(problem, at, grad);
      },
      [](absl::Span<const double> from, const std::vector<double>& grad, double step,
         absl::Span<double> to) {
        for (size_t i = 0; i < from.size(); ++i) to[i] = from[i] - step * grad[i];
      });
}

absl::StatusOr<SolverReport> DescendOrientations(const OrientationProblem& problem,
                                                 absl::Span<const uint8_t> fixed,
                                                 const SolverControl& control,
                                                 absl::Span<double> x) {
  const Timeline& tl = *problem.timeline;
  return Descend(
      fixed, WithRoundingFloor(control, tl.size(), tl.MedianStep(), problem.beta), x, tl.size(),
      [&](absl::Span<const double> at, absl::Span<double> grad) {
        return LinearizeOrientation(problem, at, grad, {}, control.cancelled);
      },
      [](absl::Span<const double> from, const std::vector<double>& grad, double step,
         absl::Span<double> to) {
        for (size_t j = 0; j < from.size() / 4; ++j) {
          const Vec3 w(grad[3 * j], grad[3 * j + 1], grad[3 * j + 2]);
          StoreQuat((LoadQuat(&from[4 * j]) * Exp(-step * w)).normalized(), &to[4 * j]);
        }
      });
}

}  // namespace posefair
