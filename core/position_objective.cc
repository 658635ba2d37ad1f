// Evaluation of eq. (22) and its gradient, term by term over frames and energy rows.
#include "core/position_objective.h"

#include <algorithm>

namespace posefair {
namespace {

double WeightOf(const PositionProblem& p, int64_t k) {
  return p.weight.empty() ? 1.0 : p.weight[k];
}

// Adds alpha * dE/dx to grad (if non-empty) and returns E.
double EnergyAndGradient(const Timeline& tl, absl::Span<const double> x, double alpha,
                         absl::Span<double> grad) {
  double energy = 0;
  for (int64_t i = 1; i + 1 < tl.size(); ++i) {
    const SecondDifference s = tl.Difference(i);
    for (int d = 0; d < 3; ++d) {
      const double e =
          s.a * x[3 * (i - 1) + d] + s.b * x[3 * i + d] + s.c * x[3 * (i + 1) + d];
      energy += e * e;
      if (!grad.empty()) {
        grad[3 * (i - 1) + d] += 2 * alpha * s.a * e;
        grad[3 * i + d] += 2 * alpha * s.b * e;
        grad[3 * (i + 1) + d] += 2 * alpha * s.c * e;
      }
    }
  }
  return energy;
}

// Adds dD/dx to grad (if non-empty) and returns D.
double DistanceAndGradient(const PositionProblem& p, absl::Span<const double> x,
                           absl::Span<double> grad) {
  const Timeline& tl = *p.timeline;
  double distance = 0;
  for (int64_t j = 0; j < tl.size() && !p.data.empty(); ++j) {
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = WeightOf(p, k);
      if (w == 0) continue;
      for (int d = 0; d < 3; ++d) {
        const double r = x[3 * j + d] - p.data[3 * k + d];
        distance += w * r * r;
        if (!grad.empty()) grad[3 * j + d] += 2 * w * r;
      }
    }
  }
  return distance;
}

}  // namespace

double PositionDistance(const PositionProblem& problem, absl::Span<const double> x) {
  return DistanceAndGradient(problem, x, {});
}

double PositionEnergy(const Timeline& timeline, absl::Span<const double> x) {
  return EnergyAndGradient(timeline, x, 0, {});
}

double PositionObjective(const PositionProblem& problem, absl::Span<const double> x,
                         absl::Span<double> grad) {
  std::fill(grad.begin(), grad.end(), 0.0);
  const double distance = DistanceAndGradient(problem, x, grad);
  return distance + problem.alpha * EnergyAndGradient(*problem.timeline, x, problem.alpha, grad);
}

}  // namespace posefair
