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
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

// A curve seen as the linear smoother of cross_validation.h at the current iterate.
struct Linearisation {
  std::vector<double> y;       // 3 per frame (0 where the weight is 0)
  std::vector<double> length;  // |residual| per frame: what the robust loss sees
  // The residuals, 3 per frame, for the robust scale; orientations leave it empty and y is
  // theirs.
  std::vector<double> residual;
  absl::Span<const double> Residuals() const { return residual.empty() ? y : residual; }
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

// The weights GCV may choose between: up to 0.9 of Nyquist (near interpolation, where clean
// data's criterion turns), down to 0.02 Hz, but never beyond lambda / h^4 = 1e11, past which
// the band's factorisation loses its positive pivots to rounding on long tracks (seen at 2e14
// with 1e6 frames at 1 kHz).
GcvSearch WideSearch(double h, const SolverControl& control) {
  const double top_cutoff = 0.9 * 0.5 / h;
  GcvSearch wide;
  wide.lambda_min = WeightFromCutoff(top_cutoff, h);
  wide.lambda_max =
      std::min(WeightFromCutoff(std::min(0.02, 0.05 * top_cutoff), h), 1e11 * h * h * h * h);
  wide.cancelled = control.cancelled;
  wide.run_jobs = control.run_jobs;
  return wide;
}

// A choice within this distance of an end of the range (in log lambda; 1.2% in cutoff) is that
// end: the grid holds both ends exactly, and a criterion still falling there picks the end.
constexpr double kBoundTolerance = 0.05;

SearchBound BoundOf(double weight, const GcvSearch& wide) {
  if (std::abs(std::log(weight / wide.lambda_min)) < kBoundTolerance) {
    return SearchBound::kHighestCutoff;
  }
  if (std::abs(std::log(weight / wide.lambda_max)) < kBoundTolerance) {
    return SearchBound::kLowestCutoff;
  }
  return SearchBound::kNone;
}

// The hat matrix's trace and N with no energy term (fewer than 3 instants, where EvaluateGcv's
// band is singular at a missing instant): each observed instant is fitted by its frames'
// weighted mean, one parameter a coordinate.
GcvPoint TraceWithoutEnergy(const LinearSmoothing& p) {
  const Timeline& tl = *p.timeline;
  GcvPoint point;
  for (int64_t j = 0; j < tl.size(); ++j) {
    bool observed = false;
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      if (!p.weight.empty() && p.weight[k] == 0) continue;
      point.observations += 3;
      observed = true;
    }
    if (observed) point.trace += 3;
  }
  return point;
}

// The rounds of choose-weight / reweight / solve, as named steps: per round Linearise,
// Reweight (robust rounds after the first), ChooseWeight (GCV on the inliers), then Settled
// or Solve. Class invariant: between rounds, weights_ are the frame weights of the last solve
// and fit_ describes it.
class AdaptiveRounds {
 public:
  AdaptiveRounds(const Timeline& tl, absl::Span<const double> base_weight, double start_weight,
                 const AdaptivePlan& plan, const SolverControl& control, bool linear)
      : tl_(tl),
        base_weight_(base_weight),
        plan_(plan),
        control_(control),
        linear_(linear),
        robust_(plan.loss != RobustLoss::kNone),
        wide_(WideSearch(plan.median_step, control)),
        weights_(base_weight.begin(), base_weight.end()),
        warm_(control) {
    fit_.weight = start_weight;
    if (weights_.empty() && robust_) weights_.assign(tl.frame_count(), 1.0);
  }

  absl::StatusOr<AdaptiveFit> Run(const SolveFn& solve, const LineariseFn& linearise) {
    for (int round = 0; round < std::max(1, plan_.max_rounds); ++round) {
      double weight = fit_.weight;
      linearise(weights_, lin_);
      std::vector<double> next = round > 0 && robust_ ? Reweight(round) : weights_;
      const std::vector<double> inliers = InlierWeights(round);
      const LinearSmoothing problem{
          &tl_, lin_.y,
          inliers.empty() ? absl::Span<const double>(next) : absl::Span<const double>(inliers),
          lin_.offset};
      if (absl::Status s = ChooseWeight(round, problem, weight); !s.ok()) return s;
      if (round > 0 && std::abs(std::log(weight / fit_.weight)) < 0.01 &&
          MaxChange(next, weights_) < 1e-3) {
        break;  // settled: the last solve stands
      }
      if (absl::Status s = Solve(round, weight, next, solve); !s.ok()) return s;
      if (linear_ && !robust_) break;  // one GCV choice is exact for a linear curve
    }
    if (plan_.automatic) DescribeSearch();
    return fit_;
  }

 private:
  // IRLS weights from the residuals of the last solve, and the outliers they mark. The first
  // rounds use Huber also for Cauchy: its convex fit puts the redescending loss in the right
  // basin.
  std::vector<double> Reweight(int round) {
    const RobustLoss loss =
        plan_.loss == RobustLoss::kCauchy && round <= 2 ? RobustLoss::kHuber : plan_.loss;
    fit_.robust_scale =
        std::max(RobustScale(lin_.Residuals(), base_weight_, trace_fraction_), plan_.scale_floor);
    RobustWeights r = ReweightFrames(loss, lin_.length, base_weight_, fit_.robust_scale);
    KeepEnds(r);
    fit_.outliers = std::move(r.outliers);
    return std::move(r.weight);
  }

  // The frames of the first and last kEndInstants (4) instants keep their weight and are never
  // outliers. Eq. (22)'s end condition leaves part of the motion's acceleration in their
  // residuals (at a weak weight up to 1/17 of a second difference: centimetres on a 1 Hz
  // vehicle track), and downweighting them lets the end follow the extrapolation further, a
  // feedback that ran to 0.8 m. Class invariant kept: r.outliers stays ascending.
  void KeepEnds(RobustWeights& r) const {
    constexpr int64_t kEndInstants = 4;
    const int64_t m = tl_.size();
    if (m <= 2 * kEndInstants) return;
    const int64_t head_end = tl_.FrameBegin(kEndInstants);
    const int64_t tail_begin = tl_.FrameBegin(m - kEndInstants);
    auto is_end = [&](int64_t k) { return k < head_end || k >= tail_begin; };
    for (int64_t k = 0; k < tl_.frame_count(); ++k) {
      if (is_end(k)) r.weight[k] = base_weight_.empty() ? 1.0 : base_weight_[k];
    }
    r.outliers.erase(std::remove_if(r.outliers.begin(), r.outliers.end(), is_end),
                     r.outliers.end());
  }

  // GCV judges the weight on the inliers alone, with their own weights: the Huber-scaled
  // weights of the outliers still pull enough to make a rougher curve look better (on raw
  // motion capture the choice drifted a decade per round towards interpolation). Empty: judge
  // with the round's weights.
  std::vector<double> InlierWeights(int round) const {
    std::vector<double> inliers;
    if (!robust_ || round == 0) return inliers;
    inliers.assign(base_weight_.begin(), base_weight_.end());
    if (inliers.empty()) inliers.assign(tl_.frame_count(), 1.0);
    for (int64_t k : fit_.outliers) inliers[k] = 0;
    return inliers;
  }

  // GCV's choice near the last one (automatic plans), or the effective parameters at the
  // named weight (robust plans, first round, for the noise scale).
  absl::Status ChooseWeight(int round, const LinearSmoothing& problem, double& weight) {
    // The same inlier set as the last search judged: the linearisation moved a little at most,
    // and for a linear curve the search would return the same weight (most later rounds).
    const bool same_inliers = robust_ && round >= 2 && fit_.outliers == judged_without_;
    if (plan_.automatic && !(linear_ && same_inliers)) {
      GcvSearch search = wide_;
      if (round > 0) {  // near the last choice: one decade each way
        search.lambda_min = std::max(wide_.lambda_min, weight / 10);
        search.lambda_max = std::min(wide_.lambda_max, weight * 10);
        search.grid_points = 9;
      }
      if (same_inliers) {  // a factor 2 each way
        search.lambda_min = std::max(wide_.lambda_min, weight / 2);
        search.lambda_max = std::min(wide_.lambda_max, weight * 2);
        search.grid_points = 5;
        search.refinements = 8;
      }
      if (robust_ && round > 0) judged_without_ = fit_.outliers;
      absl::StatusOr<GcvPoint> gcv = MinimiseGcv(problem, search);
      if (gcv.ok()) {
        weight = gcv->lambda;
        fit_.gcv_score = gcv->score;
        TakeTrace(*gcv);
      } else if (gcv.status().code() == absl::StatusCode::kCancelled || round == 0) {
        return gcv.status();
      }  // else: no trial weight factored this round; the last choice stands
    } else if (robust_ && round == 0 && tl_.size() < 3) {
      TakeTrace(TraceWithoutEnergy(problem));
    } else if (robust_ && round == 0) {
      ASSIGN_OR_RETURN(const GcvPoint at, EvaluateGcv(problem, weight));
      TakeTrace(at);
    }
    return absl::OkStatus();
  }

  void DescribeSearch() {
    const double h = plan_.median_step;
    fit_.lowest_cutoff_hz = CutoffFromWeight(wide_.lambda_max, h);
    fit_.highest_cutoff_hz = CutoffFromWeight(wide_.lambda_min, h);
    fit_.search_bound = BoundOf(fit_.weight, wide_);
  }

  void TakeTrace(const GcvPoint& point) {
    fit_.effective_parameters = point.trace;
    trace_fraction_ = point.observations > 0 ? point.trace / point.observations : 0;
  }

  // The round's solve, warm after the first; "before" in the fit means the input.
  absl::Status Solve(int round, double weight, std::vector<double>& next, const SolveFn& solve) {
    ASSIGN_OR_RETURN(SolverReport report, solve(weight, next, round == 0 ? control_ : warm_));
    if (round == 0) {
      input_terms_ = report.start;
      warm_.gradient_scale = report.initial_gradient_norm;
    }
    fit_.report = std::move(report);
    fit_.report.start = input_terms_;
    fit_.weight = weight;
    fit_.rounds = round + 1;
    weights_ = std::move(next);
    return absl::OkStatus();
  }

  const Timeline& tl_;
  const absl::Span<const double> base_weight_;
  const AdaptivePlan& plan_;
  const SolverControl& control_;
  const bool linear_;
  const bool robust_;
  const GcvSearch wide_;
  std::vector<double> weights_;  // the caller's, times the robust factors
  SolverControl warm_;           // later rounds start near their optimum
  AdaptiveFit fit_;
  Linearisation lin_;
  double trace_fraction_ = 0;
  ObjectiveTerms input_terms_;
  std::vector<int64_t> judged_without_;  // the outliers the last GCV search left out
};

absl::StatusOr<AdaptiveFit> Adapt(const Timeline& tl, absl::Span<const double> base_weight,
                                  double start_weight, const AdaptivePlan& plan,
                                  const SolverControl& control, bool linear, const SolveFn& solve,
                                  const LineariseFn& linearise) {
  AdaptiveRounds rounds(tl, base_weight, start_weight, plan, control, linear);
  return rounds.Run(solve, linearise);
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
    return FairPositionInstants(q, plan.fixed, method, c, x);
  };
  const LineariseFn linearise = [&](absl::Span<const double> weights, Linearisation& out) {
    // Positions are linear: y is the data itself; only the residual lengths follow x.
    if (out.y.empty()) out.y.assign(p.data.begin(), p.data.end());
    out.length.assign(tl.frame_count(), 0.0);
    out.residual.resize(3 * tl.frame_count());
    for (int64_t j = 0; j < tl.size(); ++j) {
      for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
        double s = 0;
        for (int d = 0; d < 3; ++d) {
          const double r = p.data[3 * k + d] - x[3 * j + d];
          out.residual[3 * k + d] = r;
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
    return FairOrientationInstants(q, plan.fixed, method, c, x);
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
