// Evaluation of eq. (22) in one pass over instants: the gradient at instant j needs the energy
// terms at j-1, j and j+1, so a ring of three is carried along instead of a gradient array.
#include "core/batch/internal/position_objective.h"

#include <cmath>

namespace posefair {
namespace {

struct Term {
  SecondDifference s{0, 0, 0};
  double e[3] = {0, 0, 0};  // the divided difference, per coordinate; zero outside 1..m-2
};

inline void ComputeTerm(const Timeline& tl, const double* x, int64_t i, Term& t) {
  if (i < 1 || i + 1 >= tl.size()) {
    t = Term();
    return;
  }
  t.s = tl.Difference(i);
  const double* p = x + 3 * (i - 1);
  for (int d = 0; d < 3; ++d) t.e[d] = t.s.a * p[d] + t.s.b * p[3 + d] + t.s.c * p[6 + d];
}

template <bool kGradient>
ObjectiveTerms Evaluate(const PositionProblem& p, absl::Span<const double> x,
                        absl::Span<double> grad, double* gradient_norm) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  ObjectiveTerms terms;
  double grad_squared = 0;
  Term ring[3];
  ComputeTerm(tl, x.data(), 0, ring[0]);
  ComputeTerm(tl, x.data(), 1, ring[1]);
  const bool plain = p.weight.empty() && !tl.has_repeated_times();
  for (int64_t j = 0; j < m; ++j) {
    const Term& cur = ring[j % 3];
    const Term& next = ring[(j + 1) % 3];
    const Term& prev = ring[(j + 2) % 3];  // term j-1 (zero for j = 0: never computed)
    double g[3] = {0, 0, 0};
    if (!p.data.empty()) {
      const int64_t begin = plain ? j : tl.FrameBegin(j);
      const int64_t end = plain ? j + 1 : tl.FrameBegin(j + 1);
      for (int64_t k = begin; k < end; ++k) {
        const double w = p.weight.empty() ? 1.0 : p.weight[k];
        if (w == 0) continue;
        double r2 = 0;
        for (int d = 0; d < 3; ++d) {
          const double r = x[3 * j + d] - p.data[3 * k + d];
          r2 += r * r;
          if (kGradient) g[d] += 2 * w * r;
        }
        terms.distance += w * r2;
        terms.AddResidual(r2);
      }
    }
    for (int d = 0; d < 3; ++d) {
      terms.energy += cur.e[d] * cur.e[d];
      if (kGradient) {
        // dE/dx_j: x_j enters term j-1 with c, term j with b and term j+1 with a.
        g[d] += 2 * p.alpha * (prev.s.c * prev.e[d] + cur.s.b * cur.e[d] + next.s.a * next.e[d]);
        grad_squared += g[d] * g[d];
        if (!grad.empty()) grad[3 * j + d] = g[d];
      }
    }
    ComputeTerm(tl, x.data(), j + 2, ring[(j + 2) % 3]);  // replaces term j-1
  }
  terms.objective = terms.distance + p.alpha * terms.energy;
  if (gradient_norm != nullptr) *gradient_norm = std::sqrt(grad_squared);
  return terms;
}

}  // namespace

ObjectiveTerms EvaluatePositions(const PositionProblem& p, absl::Span<const double> x,
                                 absl::Span<double> grad, double* gradient_norm) {
  if (grad.empty() && gradient_norm == nullptr) return Evaluate<false>(p, x, grad, nullptr);
  return Evaluate<true>(p, x, grad, gradient_norm);
}

}  // namespace posefair
