// Per-instant aggregation and gap interpolation, shared by both curves through one walk over
// the observed instants.
#include "core/batch/internal/initial_guess.h"

#include <limits>

#include "core/numerics/quaternion.h"

namespace posefair {
namespace {

double WeightOf(absl::Span<const double> weight, int64_t k) {
  return weight.empty() ? 1.0 : weight[k];
}

// Calls fill(j, left, right, t) for every missing instant j, with the nearest observed
// instants left/right (-1 where none) and t in [0, 1] its position between them in time.
template <typename Fill>
void ForEachMissing(const Timeline& tl, absl::Span<const uint8_t> observed, Fill fill) {
  const int64_t m = tl.size();
  int64_t left = -1;
  for (int64_t j = 0; j < m;) {
    if (observed[j]) {
      left = j++;
      continue;
    }
    int64_t right = j;
    while (right < m && !observed[right]) ++right;
    if (right == m) right = -1;
    for (; j < m && !observed[j]; ++j) {
      double t = 0;
      if (left >= 0 && right >= 0) {
        t = (tl.instants()[j] - tl.instants()[left]) / (tl.instants()[right] - tl.instants()[left]);
      } else if (left < 0) {
        t = 1;
      }
      fill(j, left, right, t);
    }
  }
}

// The weighted geodesic mean of instant j's frames, D's optimum there, from `start` (its
// highest-weight frame): x <- x exp(sum w_k log(x^-1 q_k) / sum w_k), the fixed point where D's
// gradient over right perturbations, -2 sum w_k log(x^-1 q_k), vanishes; until the step is at
// rounding or stops shrinking.
Quat GeodesicMean(const OrientationProblem& p, int64_t j, Quat x) {
  const Timeline& tl = *p.timeline;
  constexpr int kMaxSteps = 64;
  double last = std::numeric_limits<double>::infinity();
  for (int step = 0; step < kMaxSteps; ++step) {
    Vec3 sum = Vec3::Zero();
    double total = 0;
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = WeightOf(p.weight, k);
      if (w == 0) continue;
      sum += w * Log(x.conjugate() * LoadQuat(&p.data[4 * k]).normalized());
      total += w;
    }
    const Vec3 v = sum / total;
    if (!(v.norm() < last)) break;
    last = v.norm();
    x = (x * Exp(v)).normalized();
    if (last <= 4 * std::numeric_limits<double>::epsilon()) break;
  }
  return x;
}

}  // namespace

std::vector<uint8_t> ObservedInstants(const Timeline& tl, absl::Span<const double> weight) {
  std::vector<uint8_t> observed(tl.size(), 0);
  for (int64_t j = 0; j < tl.size(); ++j) {
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      if (WeightOf(weight, k) > 0) observed[j] = 1;
    }
  }
  return observed;
}

void InitialPositions(const PositionProblem& p, absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const std::vector<uint8_t> observed = ObservedInstants(tl, p.weight);
  for (int64_t j = 0; j < tl.size(); ++j) {
    double total = 0;
    double sum[3] = {0, 0, 0};
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = WeightOf(p.weight, k);
      if (w == 0) continue;
      total += w;
      for (int d = 0; d < 3; ++d) sum[d] += w * p.data[3 * k + d];
    }
    for (int d = 0; d < 3; ++d) x[3 * j + d] = total > 0 ? sum[d] / total : 0;
  }
  ForEachMissing(tl, observed, [&](int64_t j, int64_t left, int64_t right, double t) {
    for (int d = 0; d < 3; ++d) {
      const double a = left >= 0 ? x[3 * left + d] : x[3 * right + d];
      const double b = right >= 0 ? x[3 * right + d] : a;
      x[3 * j + d] = a + t * (b - a);
    }
  });
}

void InitialOrientations(const OrientationProblem& p, absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const std::vector<uint8_t> observed = ObservedInstants(tl, p.weight);
  for (int64_t j = 0; j < tl.size(); ++j) {
    double best = 0;
    int frames = 0;
    Quat q = Quat::Identity();
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = WeightOf(p.weight, k);
      frames += w > 0;
      if (w > best) {
        best = w;
        q = LoadQuat(&p.data[4 * k]).normalized();
      }
    }
    if (frames > 1) q = GeodesicMean(p, j, q);
    StoreQuat(q, &x[4 * j]);
  }
  ForEachMissing(tl, observed, [&](int64_t j, int64_t left, int64_t right, double t) {
    const Quat a = LoadQuat(&x[4 * (left >= 0 ? left : right)]);
    const Quat b = right >= 0 ? LoadQuat(&x[4 * right]) : a;
    // Shortest path: a * exp(t log(a^-1 b)).
    StoreQuat(a * Exp(t * Log(a.conjugate() * b)), &x[4 * j]);
  });
}

}  // namespace posefair
