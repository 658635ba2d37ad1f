// Levenberg-Marquardt on SO(3)^m: the step solves (H + lambda diag H) w = -grad with H the
// Gauss-Newton band from orientation_objective, then x_j <- x_j exp(w_j).
#include "core/orientation_fairing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/banded.h"
#include "core/quaternion.h"

namespace posefair {
namespace {

// Damping schedule (Nielsen's rule would also do; this simple one keeps pure Gauss-Newton
// steps, which converge in a handful of iterations here, whenever they are accepted).
constexpr double kInitialDamping = 1e-4;
constexpr double kDampingGrowth = 10;
constexpr double kMaxDamping = 1e12;

double Norm(absl::Span<const double> v) {
  double s = 0;
  for (double e : v) s += e * e;
  return std::sqrt(s);
}

// Fixed instants: zero gradient and identity rows without coupling, so their step is zero.
void PinFixed(absl::Span<const uint8_t> fixed, absl::Span<double> grad,
              absl::Span<BlockBandRow> rows) {
  if (fixed.empty()) return;
  const int64_t m = static_cast<int64_t>(rows.size());
  for (int64_t j = 0; j < m; ++j) {
    if (!fixed[j]) continue;
    grad[3 * j] = grad[3 * j + 1] = grad[3 * j + 2] = 0;
    rows[j].diag.setIdentity();
    rows[j].sub1.setZero();
    rows[j].sub2.setZero();
    if (j + 1 < m) rows[j + 1].sub1.setZero();
    if (j + 2 < m) rows[j + 2].sub2.setZero();
  }
}

}  // namespace

absl::StatusOr<SolverReport> SolveOrientationsExact(const OrientationProblem& problem,
                                                   absl::Span<const uint8_t> fixed,
                                                   const SolverControl& control,
                                                   absl::Span<double> x) {
  const int64_t m = problem.timeline->size();
  std::vector<BlockBandRow> rows(m);
  std::vector<double> grad(3 * m);
  std::vector<double> backup(4 * m);

  auto linearize = [&]() {
    const double g = LinearizeOrientation(problem, x, absl::MakeSpan(grad), absl::MakeSpan(rows));
    PinFixed(fixed, absl::MakeSpan(grad), absl::MakeSpan(rows));
    return g;
  };

  SolverReport report;
  report.objective = linearize();
  report.gradient_norm = report.initial_gradient_norm = Norm(grad);
  double lambda = 0;  // start with pure Gauss-Newton
  while (true) {
    if (report.gradient_norm <= control.tolerance * report.initial_gradient_norm) {
      report.converged = true;
      break;
    }
    if (report.iterations >= control.max_iterations) break;
    if (control.cancelled && control.cancelled()) {
      return absl::CancelledError("orientation solve cancelled");
    }
    ++report.iterations;
    if (lambda > 0) {
      for (BlockBandRow& r : rows) r.diag.diagonal() *= 1 + lambda;
    }
    const absl::Status factored = FactorBlockPentadiagonal(absl::MakeSpan(rows));
    bool accepted = false;
    if (factored.ok()) {
      for (double& g : grad) g = -g;
      SolveBlockPentadiagonal(rows, absl::MakeSpan(grad));  // grad now holds the step
      std::copy(x.begin(), x.end(), backup.begin());
      for (int64_t j = 0; j < m; ++j) {
        const Vec3 step(grad[3 * j], grad[3 * j + 1], grad[3 * j + 2]);
        StoreQuat((LoadQuat(&x[4 * j]) * Exp(step)).normalized(), &x[4 * j]);
      }
      const double candidate = linearize();
      // Rounding can raise G by an ulp or so at the optimum; that is no reason to damp.
      const double slack = 8 * std::numeric_limits<double>::epsilon() * report.objective;
      if (std::isfinite(candidate) && candidate <= report.objective + slack) {
        accepted = true;
        report.objective = candidate;
        report.gradient_norm = Norm(grad);
        lambda = lambda > kInitialDamping ? lambda / kDampingGrowth : 0;
      }
    }
    if (!accepted) {
      if (factored.ok()) std::copy(backup.begin(), backup.end(), x.begin());
      lambda = lambda == 0 ? kInitialDamping : lambda * kDampingGrowth;
      if (lambda > kMaxDamping) {
        // No descent is possible at working precision: stop and say so (converged stays false).
        report.objective = linearize();
        report.gradient_norm = Norm(grad);
        break;
      }
      report.objective = linearize();
    }
  }
  return report;
}

}  // namespace posefair
