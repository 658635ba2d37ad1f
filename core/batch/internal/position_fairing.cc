// Assembles the band of eq. (22) from the energy rows of the timeline and solves it: a Toeplitz
// fast path for uniform steps, one fused pass otherwise, and fixed instants moved across.
#include "core/batch/internal/position_fairing.h"

#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/numerics/internal/banded.h"
#include "core/numerics/internal/energy_band.h"

namespace posefair {
namespace {

// Row j of the right-hand side W P into sum (3 values); returns W_j, the instant's total weight.
double WeightedSum(const PositionProblem& p, int64_t j, double* sum) {
  const Timeline& tl = *p.timeline;
  double total = 0;
  sum[0] = sum[1] = sum[2] = 0;
  for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
    const double w = p.weight.empty() ? 1.0 : p.weight[k];
    if (w == 0) continue;
    total += w;
    for (int d = 0; d < 3; ++d) sum[d] += w * p.data[3 * k + d];
  }
  return total;
}

// The alpha -> 0 limit: observed instants are fixed at their weighted means (written into
// fixed_values, fixed marked); true when none is missing, so nothing is left to solve. rows
// hold W_j and x W P on entry.
bool FixObservedMeans(const BandRows& rows, absl::Span<const double> x,
                      std::vector<uint8_t>& fixed, std::vector<double>& fixed_values) {
  const int64_t m = static_cast<int64_t>(rows.size());
  if (fixed.empty()) {
    fixed.assign(m, 0);
    fixed_values.assign(3 * m, 0.0);
  }
  bool any_missing = false;
  for (int64_t j = 0; j < m; ++j) {
    if (fixed[j]) continue;
    if (rows[j].diag > 0) {
      for (int d = 0; d < 3; ++d) fixed_values[3 * j + d] = x[3 * j + d] / rows[j].diag;
      fixed[j] = 1;
    } else {
      any_missing = true;
    }
  }
  return !any_missing;
}

// Moves the fixed instants' columns to the right-hand side x, then makes their rows
// identities with their values as the right-hand side.
void ImposeFixed(absl::Span<const uint8_t> fixed, absl::Span<const double> fixed_values,
                 BandRows& rows, absl::Span<double> x) {
  const int64_t m = static_cast<int64_t>(rows.size());
  for (int64_t j = 0; j < m; ++j) {
    if (!fixed[j]) continue;
    const std::pair<int64_t, double> couplings[4] = {{j - 2, j >= 2 ? rows[j].sub2 : 0},
                                                     {j - 1, j >= 1 ? rows[j].sub1 : 0},
                                                     {j + 1, j + 1 < m ? rows[j + 1].sub1 : 0},
                                                     {j + 2, j + 2 < m ? rows[j + 2].sub2 : 0}};
    for (const auto& [r, a] : couplings) {
      if (a == 0 || fixed[r]) continue;
      for (int d = 0; d < 3; ++d) x[3 * r + d] -= a * fixed_values[3 * j + d];
    }
  }
  for (int64_t j = 0; j < m; ++j) {
    if (!fixed[j]) continue;
    rows[j] = BandRow{1, 0, 0};
    if (j + 1 < m) rows[j + 1].sub1 = 0;
    if (j + 2 < m) rows[j + 2].sub2 = 0;
    for (int d = 0; d < 3; ++d) x[3 * j + d] = fixed_values[3 * j + d];
  }
}

// Fixed instants, or alpha = 0 (the observed instants then fixed at their means, the missing
// ones minimising the energy alone: unit energy weight, as any positive weight gives the same).
absl::Status SolveWithFixedInstants(const PositionProblem& p, absl::Span<const uint8_t> fixed_in,
                                    absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  std::vector<uint8_t> fixed(fixed_in.begin(), fixed_in.end());
  // The right-hand side W P builds up in x, except at fixed instants, whose values x holds.
  std::vector<double> fixed_values;
  if (!fixed.empty()) fixed_values.assign(x.begin(), x.end());
  BandRows rows(m);
  for (int64_t j = 0; j < m; ++j) rows[j].diag = WeightedSum(p, j, &x[3 * j]);
  double alpha = p.alpha;
  if (alpha == 0) {
    if (FixObservedMeans(rows, x, fixed, fixed_values)) {
      std::copy(fixed_values.begin(), fixed_values.end(), x.begin());
      return absl::OkStatus();
    }
    alpha = 1;
    for (int64_t j = 0; j < m; ++j) rows[j].diag = 0;
    std::fill(x.begin(), x.end(), 0.0);
  }
  AddEnergyBand(tl, alpha, absl::MakeSpan(rows));
  if (!fixed.empty()) ImposeFixed(fixed, fixed_values, rows, x);
  absl::StatusOr<PentadiagonalFactor> factor = PentadiagonalFactor::Factor(std::move(rows));
  if (!factor.ok()) return factor.status();
  factor->Solve<3>(x.data(), 3);
  return absl::OkStatus();
}

// True when some frame of instant j has a positive weight (weight non-empty).
bool Observed(const PositionProblem& p, int64_t j) {
  const Timeline& tl = *p.timeline;
  for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
    if (p.weight[k] > 0) return true;
  }
  return false;
}

// x at instants [begin, end) on the line through instants `at` and `other` (PointOnLine).
void ExtendOnLine(const Timeline& tl, int64_t at, int64_t other, int64_t begin, int64_t end,
                  absl::Span<double> x) {
  const absl::Span<const double> t = tl.instants();
  for (int64_t j = begin; j < end; ++j) {
    PointOnLine(t[j], t[at], &x[3 * at], t[other], &x[3 * other], &x[3 * j]);
  }
}

// Instants [first, last] observed at both ends, solved as a problem of their own; the open ends
// around them on the lines through their end instants.
absl::Status SolveObservedSpan(const PositionProblem& p, int64_t first, int64_t last,
                               absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const Timeline span(tl, first, last + 1);
  const int64_t begin = tl.FrameBegin(first), frames = span.frame_count();
  const PositionProblem inner{&span, p.data.subspan(3 * begin, 3 * frames),
                              p.weight.subspan(begin, frames), p.alpha};
  const absl::Status s =
      SolvePositionsExact(inner, {}, x.subspan(3 * first, 3 * (last + 1 - first)));
  if (!s.ok()) return s;
  ExtendOnLine(tl, first, first + 1, 0, first, x);
  ExtendOnLine(tl, last, last - 1, last + 1, tl.size(), x);
  return absl::OkStatus();
}

}  // namespace

absl::Status SolvePositionsExact(const PositionProblem& p, absl::Span<const uint8_t> fixed,
                                 absl::Span<double> x) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  // Under 3 instants there is no energy term (and a single instant no step for kappa).
  if (!fixed.empty() || !(p.alpha > 0) || m < 3) return SolveWithFixedInstants(p, fixed, x);

  // Open ends: a line through the observed end's two instants zeroes every energy term beyond
  // it whatever the rest, so the optimum there is that line. In the band those instants would
  // carry the span's rounding out along near-null rows (a run of k: condition ~k^4).
  if (!p.weight.empty() && (!Observed(p, 0) || !Observed(p, m - 1))) {
    int64_t first = 0, last = m - 1;
    while (first < m && !Observed(p, first)) ++first;
    while (last > first && !Observed(p, last)) --last;
    if (last > first) return SolveObservedSpan(p, first, last, x);
  }

  // The common case of a regular tracker: uniform steps, one weight for all.
  if (const double w = CommonWeight(tl, p.weight); w > 0 && tl.uniform()) {
    // (w I + alpha K) x = w p  <=>  (I + alpha/(w h^4) D2^T D2) x = p.
    const double h = tl.UniformStep();
    const double kappa = p.alpha / (w * h * h * h * h);
    std::copy(p.data.begin(), p.data.end(), x.begin());
    PentadiagonalFactor::FactorUniform(m, 1.0, kappa).Solve<3>(x.data(), 3);
    return absl::OkStatus();
  }

  // General steps or weights: one pass assembles and factors the band and runs the forward
  // substitution on W P as it is summed; the second substitutes back.
  auto solve = [&](auto weighted_row) {
    absl::StatusOr<PentadiagonalFactor> factor =
        FactorEnergyBandForward<3>(tl, p.weight, p.alpha, x.data(), 3, weighted_row);
    if (!factor.ok()) return factor.status();
    factor->BackSubstitute<3>(x.data(), 3, [](int64_t, const double*, double) {});
    return absl::OkStatus();
  };
  if (tl.has_repeated_times()) {
    return solve([&p](int64_t j, double* b) { WeightedSum(p, j, b); });
  }
  // One frame an instant: row j of W P is w_j p_j, WeightedSum's values without its loop over
  // frames, which cost half as much again as the rest of the solve.
  const double* data = p.data.data();
  if (p.weight.empty()) {
    return solve([data](int64_t j, double* b) {
      // Element by element: with std::copy_n, GCC 12 made this loop 13.9 ns a row, not 9.3.
      for (int d = 0; d < 3; ++d) b[d] = data[3 * j + d];
    });
  }
  const double* weight = p.weight.data();
  return solve([data, weight](int64_t j, double* b) {
    const double w = weight[j];
    for (int d = 0; d < 3; ++d) b[d] = w == 0 ? 0.0 : w * data[3 * j + d];
  });
}

}  // namespace posefair
