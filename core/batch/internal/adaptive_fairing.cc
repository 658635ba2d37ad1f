// The rounds behind automatic strength and robust loss, shared by both curves: each curve
// supplies its exact solve and its linearisation at the current iterate.
#include "core/batch/internal/adaptive_fairing.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "core/batch/internal/cross_validation.h"
#include "core/batch/internal/curve_fairing.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/quaternion.h"

namespace posefair {
namespace {

// A curve seen as the linear smoother of cross_validation.h at the current iterate.
struct Linearisation {
  std::vector<double> y;       // 3 per frame (0 where the weight is 0)
  std::vector<double> length;  // |residual| per frame: what the robust loss sees
  std::vector<double> offset;  // 3 per instant, or empty
};

using SolveFn = std::function<absl::StatusOr<SolverReport>(
    double weight, absl::Span<const double> weights, const SolverControl& control)>;
using LineariseFn = std::function<void(absl::Span<const double> weights, Linearisation& out)>;

double MaxChange(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return 1;
  double change = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    change = std::max(change, std::abs(a[k] - b[k]) / std::max(1e-12, std::max(a[k], b[k])));
  }
  return change;
}

absl::StatusOr<AdaptiveFit> Adapt(const Timeline& tl, absl::Span<const double> base_weight,
                                  double start_weight, const AdaptivePlan& plan,
                                  const SolverControl& control, bool linear, const SolveFn& solve,
                                  const LineariseFn& linearise) {
  AdaptiveFit fit;
  fit.weight = start_weight;
  const double h = plan.median_step;
  const double top_cutoff = 0.4 * 0.5 / h;
  GcvSearch wide;
  wide.lambda_min = WeightFromCutoff(top_cutoff, h);
  // The stiff end: 0.02 Hz, but never beyond lambda / h^4 = 1e11, past which the band's
  // factorisation loses its positive pivots to rounding on long tracks (seen at 2e14 with
  // 1e6 frames at 1 kHz).
  wide.lambda_max =
      std::min(WeightFromCutoff(std::min(0.02, 0.1 * top_cutoff), h), 1e11 * h * h * h * h);
  wide.cancelled = control.cancelled;
  const bool robust = plan.loss != RobustLoss::kNone;
  // Frame weights of the current round: the caller's, times the robust factors.
  std::vector<double> weights(base_weight.begin(), base_weight.end());
  if (weights.empty() && robust) weights.assign(tl.frame_count(), 1.0);
  double trace_fraction = 0;
  Linearisation lin;
  SolverControl warm = control;  // later rounds start near their optimum
  ObjectiveTerms input_terms;
  std::vector<int64_t> judged_without;  // the outliers the last GCV search left out
  for (int round = 0; round < std::max(1, plan.max_rounds); ++round) {
    double weight = fit.weight;
    std::vector<double> next = weights;
    linearise(weights, lin);
    if (round > 0 && robust) {
      // The first rounds use Huber also for Cauchy: its convex fit puts the redescending loss
      // in the right basin.
      const RobustLoss loss =
          plan.loss == RobustLoss::kCauchy && round <= 2 ? RobustLoss::kHuber : plan.loss;
      fit.robust_scale = RobustScale(lin.length, base_weight, trace_fraction);
      RobustWeights r = ReweightFrames(loss, lin.length, base_weight, fit.robust_scale);
      next = std::move(r.weight);
      fit.outliers = std::move(r.outliers);
    }
    // GCV judges the weight on the inliers alone, with their own weights: the Huber-scaled
    // weights of the outliers still pull enough to make a rougher curve look better (on raw
    // motion capture the choice drifted a decade per round towards interpolation).
    std::vector<double> inliers;
    if (robust && round > 0) {
      inliers.assign(base_weight.begin(), base_weight.end());
      if (inliers.empty()) inliers.assign(tl.frame_count(), 1.0);
      for (int64_t k : fit.outliers) inliers[k] = 0;
    }
    const LinearSmoothing problem{
        &tl, lin.y,
        inliers.empty() ? absl::Span<const double>(next) : absl::Span<const double>(inliers),
        lin.offset};
    // A linear curve's GCV problem is its data and the inlier set: when the set is the one the
    // last search judged, the search would return the same weight (most later rounds).
    const bool same_problem = linear && robust && round >= 2 && fit.outliers == judged_without;
    if (plan.automatic && !same_problem) {
      GcvSearch search = wide;
      if (round > 0) {  // near the last choice: one decade each way
        search.lambda_min = std::max(wide.lambda_min, weight / 10);
        search.lambda_max = std::min(wide.lambda_max, weight * 10);
        search.grid_points = 9;
      }
      if (robust && round >= 2 && fit.outliers == judged_without) {
        // The same inliers, only the linearisation moved a little: a factor 2 each way.
        search.lambda_min = std::max(wide.lambda_min, weight / 2);
        search.lambda_max = std::min(wide.lambda_max, weight * 2);
        search.grid_points = 5;
        search.refinements = 8;
      }
      if (robust && round > 0) judged_without = fit.outliers;
      absl::StatusOr<GcvPoint> gcv = MinimiseGcv(problem, search);
      if (gcv.ok()) {
        weight = gcv->lambda;
        fit.gcv_score = gcv->score;
        fit.effective_parameters = gcv->trace;
        trace_fraction = gcv->observations > 0 ? gcv->trace / gcv->observations : 0;
      } else if (gcv.status().code() == absl::StatusCode::kCancelled || round == 0) {
        return gcv.status();
      }  // else: no trial weight factored this round; the last choice stands
    } else if (robust && round == 0) {
      absl::StatusOr<GcvPoint> at = EvaluateGcv(problem, weight);
      if (!at.ok()) return at.status();
      fit.effective_parameters = at->trace;
      trace_fraction = at->observations > 0 ? at->trace / at->observations : 0;
    }
    if (round > 0 && std::abs(std::log(weight / fit.weight)) < 0.01 &&
        MaxChange(next, weights) < 1e-3) {
      break;  // settled: the last solve stands
    }
    absl::StatusOr<SolverReport> report = solve(weight, next, round == 0 ? control : warm);
    if (!report.ok()) return report.status();
    if (round == 0) {
      input_terms = report->start;
      warm.gradient_scale = report->initial_gradient_norm;
    }
    fit.report = *report;
    fit.report.start = input_terms;  // "before" means the input, not the last round's start
    fit.weight = weight;
    fit.rounds = round + 1;
    weights = std::move(next);
    if (linear && !robust) break;  // one GCV choice is exact for a linear curve
  }
  return fit;
}

}  // namespace

absl::StatusOr<AdaptiveFit> FairPositionsAdaptive(const PositionProblem& p,
                                                  const AdaptivePlan& plan, Method method,
                                                  const SolverControl& control,
                                                  absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const SolveFn solve = [&](double alpha, absl::Span<const double> weights,
                            const SolverControl& c) {
    const PositionProblem q{&tl, p.data, weights, alpha};
    return FairPositionInstants(q, {}, method, c, x);
  };
  const LineariseFn linearise = [&](absl::Span<const double> weights, Linearisation& out) {
    // Positions are linear: y is the data itself; only the residual lengths follow x.
    if (out.y.empty()) out.y.assign(p.data.begin(), p.data.end());
    out.length.assign(tl.frame_count(), 0.0);
    for (int64_t j = 0; j < tl.size(); ++j) {
      for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
        double s = 0;
        for (int d = 0; d < 3; ++d) {
          const double r = p.data[3 * k + d] - x[3 * j + d];
          s += r * r;
        }
        out.length[k] = std::sqrt(s);
      }
    }
    (void)weights;
  };
  return Adapt(tl, p.weight, p.alpha, plan, control, /*linear=*/true, solve, linearise);
}

absl::StatusOr<AdaptiveFit> FairOrientationsAdaptive(const OrientationProblem& p,
                                                     const AdaptivePlan& plan, Method method,
                                                     const SolverControl& control,
                                                     absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  const SolveFn solve = [&](double beta, absl::Span<const double> weights, const SolverControl& c) {
    const OrientationProblem q{&tl, p.data, weights, beta};
    return FairOrientationInstants(q, {}, method, c, x);
  };
  const LineariseFn linearise = [&](absl::Span<const double> weights, Linearisation& out) {
    // y_k = log(x^-1 q_k): the data in the tangent space at the iterate; the offset is D2^T e
    // with e the iterate's angular accelerations, eq. (19).
    out.y.assign(3 * tl.frame_count(), 0.0);
    out.length.assign(tl.frame_count(), 0.0);
    out.offset.assign(3 * m, 0.0);
    for (int64_t j = 0; j < m; ++j) {
      const Quat xj_inv = LoadQuat(&x[4 * j]).conjugate();
      for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
        if (!weights.empty() && weights[k] == 0) continue;
        const Vec3 y = Log(xj_inv * LoadQuat(&p.data[4 * k]));
        std::copy_n(y.data(), 3, &out.y[3 * k]);
        out.length[k] = y.norm();
      }
    }
    Vec3 previous = Vec3::Zero();
    for (int64_t i = 0; i + 1 < m; ++i) {
      const Vec3 u = Log(LoadQuat(&x[4 * i]).conjugate() * LoadQuat(&x[4 * (i + 1)]));
      if (i >= 1) {
        const SecondDifference s = tl.Difference(i);
        const Vec3 e = s.c * u - s.a * previous;
        for (int d = 0; d < 3; ++d) {
          out.offset[3 * (i - 1) + d] += s.a * e[d];
          out.offset[3 * i + d] += s.b * e[d];
          out.offset[3 * (i + 1) + d] += s.c * e[d];
        }
      }
      previous = u;
    }
  };
  return Adapt(tl, p.weight, p.beta, plan, control, /*linear=*/false, solve, linearise);
}

}  // namespace posefair
