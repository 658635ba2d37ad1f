// The GCV score from one banded factorisation per trial weight, and its minimisation in
// log lambda.
#include "core/batch/internal/cross_validation.h"

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "core/numerics/internal/energy_band.h"

namespace posefair {

namespace {

// What every trial weight shares: W y summed per instant, each instant's total weight and N.
// Class invariant: weighted_y has 3 entries and total 1 per instant of the problem.
struct GcvSums {
  std::vector<double> weighted_y, total;
  double observations = 0;
};

GcvSums SumsOf(const LinearSmoothing& p) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  GcvSums sums{std::vector<double>(3 * m, 0.0), std::vector<double>(m, 0.0), 0};
  for (int64_t j = 0; j < m; ++j) {
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = p.weight.empty() ? 1.0 : p.weight[k];
      if (w == 0) continue;
      sums.total[j] += w;
      sums.observations += 3;
      for (int d = 0; d < 3; ++d) sums.weighted_y[3 * j + d] += w * p.y[3 * k + d];
    }
  }
  return sums;
}

// Memory one search's trials share: the fit (3 per instant) and the factor's rows.
struct GcvScratch {
  std::vector<double> fit;
  BandRows rows;
};

// The backward pass's sums for one trial, row j as it becomes final (last row first): the RSS
// sum_k w_k |y_k - f_j(k)|^2 and the trace T = 3 sum_j W_j Z(j,j). Kept in the functor's own
// members (see PentadiagonalFactor::BackSubstitute); kOneFrame: every instant is one frame.
template <bool kOneFrame>
struct ResidualSums {
  const LinearSmoothing* p;
  const GcvSums* sums;
  double rss = 0;
  double trace = 0;

  void operator()(int64_t j, const double* x, double inverse_diagonal) {
    const Timeline& tl = *p->timeline;
    const int64_t end = kOneFrame ? j + 1 : tl.FrameBegin(j + 1);
    for (int64_t k = kOneFrame ? j : tl.FrameBegin(j); k < end; ++k) {
      const double w = p->weight.empty() ? 1.0 : p->weight[k];
      if (w == 0) continue;
      for (int d = 0; d < 3; ++d) {
        const double r = p->y[3 * k + d] - x[d];
        rss += w * r * r;
      }
    }
    trace += 3 * sums->total[j] * inverse_diagonal;
  }
};

template <bool kOneFrame>
void SumResiduals(const PentadiagonalFactor& factor, const LinearSmoothing& p,
                  const GcvSums& sums, double* fit, GcvPoint& point) {
  const ResidualSums<kOneFrame> r =
      factor.BackSubstitute<3>(fit, 3, ResidualSums<kOneFrame>{&p, &sums});
  point.rss = r.rss;
  point.trace = r.trace;
}

// One trial weight with the shared sums. The fit and the hat matrix's trace come from two
// passes: one factors the band and forms and forward-substitutes the right-hand side
// (FactorEnergyBandForward), the backward one sums the weighted residuals and
// diag((W + lambda K)^-1) (Takahashi's recurrence, PentadiagonalFactor::BackSubstitute).
absl::StatusOr<GcvPoint> EvaluateGcv(const LinearSmoothing& p, const GcvSums& sums, double lambda,
                                     GcvScratch& scratch) {
  const Timeline& tl = *p.timeline;
  scratch.fit.resize(3 * tl.size());
  GcvPoint point;
  point.lambda = lambda;
  point.observations = sums.observations;
  auto rhs = [&](int64_t j, double* b) {
    for (int d = 0; d < 3; ++d) {
      b[d] = sums.weighted_y[3 * j + d];
      if (!p.offset.empty()) b[d] -= lambda * p.offset[3 * j + d];
    }
  };
  absl::StatusOr<PentadiagonalFactor> factor = FactorEnergyBandForward<3>(
      tl, p.weight, lambda, scratch.fit.data(), 3, rhs, std::move(scratch.rows));
  if (!factor.ok()) return factor.status();
  if (tl.has_repeated_times()) {
    SumResiduals<false>(*factor, p, sums, scratch.fit.data(), point);
  } else {
    SumResiduals<true>(*factor, p, sums, scratch.fit.data(), point);
  }
  scratch.rows = std::move(*factor).ReleaseStorage();
  const double dof = point.observations - point.trace;
  point.score = dof > 0 ? point.observations * point.rss / (dof * dof)
                        : std::numeric_limits<double>::infinity();
  return point;
}

// One search's trials: each evaluated with a scratch of its own job's, then taken in trial order
// (Take), which alone decides the best point.
class GcvTrials {
 public:
  GcvTrials(const LinearSmoothing& p, const GcvSearch& s) : p_(p), s_(s), sums_(SumsOf(p)) {
    best_.score = std::numeric_limits<double>::infinity();
  }

  // V at exp(log_lambda); a weight whose band does not factor scores infinity (at the stiffest
  // weights of a long track W + lambda K is SPD only in exact arithmetic: rounding gave a
  // negative pivot at 1e6 frames, 0.02 Hz). Cancelled when s.cancelled says so.
  absl::StatusOr<GcvPoint> Evaluate(double log_lambda, GcvScratch& scratch) const {
    if (s_.cancelled && s_.cancelled()) return absl::CancelledError("smoothing cancelled");
    absl::StatusOr<GcvPoint> v = EvaluateGcv(p_, sums_, std::exp(log_lambda), scratch);
    if (v.ok()) return v;
    GcvPoint refused;
    refused.lambda = std::exp(log_lambda);
    refused.score = std::numeric_limits<double>::infinity();
    return refused;
  }

  absl::StatusOr<GcvPoint> Take(absl::StatusOr<GcvPoint> v) {
    if (v.ok() && v->score < best_.score) best_ = *v;
    return v;
  }

  absl::StatusOr<GcvPoint> Trial(double log_lambda) { return Take(Evaluate(log_lambda, scratch_)); }

  // Evaluate for every point, in two jobs at once when the search may (kParallelGridInstants),
  // results in the points' order (not yet taken).
  std::vector<absl::StatusOr<GcvPoint>> EvaluateAll(const std::vector<double>& log_lambdas) {
    std::vector<absl::StatusOr<GcvPoint>> out(log_lambdas.size(), absl::UnknownError("not run"));
    const bool at_once = s_.run_jobs && log_lambdas.size() >= 2 &&
                         p_.timeline->size() >= kParallelGridInstants;
    auto half = [&](size_t first, GcvScratch& scratch) {
      for (size_t i = first; i < log_lambdas.size(); i += at_once ? 2 : 1) {
        out[i] = Evaluate(log_lambdas[i], scratch);
      }
    };
    if (!at_once) {
      half(0, scratch_);
      return out;
    }
    GcvScratch other;
    s_.run_jobs({[&] { half(0, scratch_); }, [&] { half(1, other); }});
    return out;
  }

  const GcvPoint& best() const { return best_; }

 private:
  const LinearSmoothing& p_;
  const GcvSearch& s_;
  const GcvSums sums_;
  GcvScratch scratch_;
  GcvPoint best_;
};

}  // namespace

absl::StatusOr<GcvPoint> EvaluateGcv(const LinearSmoothing& p, double lambda) {
  GcvScratch scratch;
  return EvaluateGcv(p, SumsOf(p), lambda, scratch);
}

absl::StatusOr<GcvPoint> MinimiseGcv(const LinearSmoothing& p, const GcvSearch& s) {
  if (!(s.lambda_min > 0) || !(s.lambda_max >= s.lambda_min) || s.grid_points < 2) {
    return absl::InvalidArgumentError("GCV search needs 0 < lambda_min <= lambda_max");
  }
  const double lo = std::log(s.lambda_min), hi = std::log(s.lambda_max);
  const double step = (hi - lo) / (s.grid_points - 1);
  GcvTrials trials(p, s);
  std::vector<double> grid(s.grid_points);
  for (int i = 0; i < s.grid_points; ++i) grid[i] = lo + i * step;
  std::vector<absl::StatusOr<GcvPoint>> values = trials.EvaluateAll(grid);
  int best_index = 0;
  for (int i = 0; i < s.grid_points; ++i) {
    absl::StatusOr<GcvPoint> v = trials.Take(std::move(values[i]));
    if (!v.ok()) return v.status();
    if (v->score <= trials.best().score) best_index = i;
  }
  // Golden section between the grid neighbours of the best point.
  double a = lo + std::max(0, best_index - 1) * step;
  double b = lo + std::min(s.grid_points - 1, best_index + 1) * step;
  const double ratio = (std::sqrt(5.0) - 1) / 2;
  double c = b - ratio * (b - a), d = a + ratio * (b - a);
  std::vector<absl::StatusOr<GcvPoint>> pair = trials.EvaluateAll({c, d});
  absl::StatusOr<GcvPoint> fc = trials.Take(std::move(pair[0]));
  absl::StatusOr<GcvPoint> fd = trials.Take(std::move(pair[1]));
  for (int i = 0; i < s.refinements; ++i) {
    if (!fc.ok()) return fc.status();
    if (!fd.ok()) return fd.status();
    if (fc->score < fd->score) {
      b = d;
      d = c;
      fd = fc;
      c = b - ratio * (b - a);
      fc = trials.Trial(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + ratio * (b - a);
      fd = trials.Trial(d);
    }
  }
  if (!fc.ok()) return fc.status();
  if (!fd.ok()) return fd.status();
  if (!std::isfinite(trials.best().score)) {
    return absl::FailedPreconditionError("no smoothing weight could be factored for GCV");
  }
  return trials.best();
}

}  // namespace posefair
