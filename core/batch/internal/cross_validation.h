// Generalised cross-validation (Craven & Wahba 1979, as in Woltring's GCVSPL for motion
// capture): the energy weight of eq. (22) chosen from the data alone, O(m) per trial weight.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_CROSS_VALIDATION_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_CROSS_VALIDATION_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {

// The linear smoother both curves reduce to: f (3 per instant) minimising
//   sum_k w_k |y_k - f_j(k)|^2 + lambda |D2 f + e|^2,
// i.e. (W + lambda D2^T D2) f = W y - lambda g with g = D2^T e. Positions are eq. (22) itself
// (y = p, g = 0). Orientations are eq. (23) linearised at an iterate x: y_k = log(x^-1 q_k),
// f the right perturbation of x, e the iterate's angular accelerations (eq. 19), the Jacobians
// of the relative rotations taken as the identity (their error is O(|u|^2), u the rotation
// between successive instants).
struct LinearSmoothing {
  const Timeline* timeline = nullptr;  // needs size() >= 3 and two observed instants
  absl::Span<const double> y;          // 3 per frame
  absl::Span<const double> weight;     // 1 per frame (>= 0), or empty for all 1
  absl::Span<const double> offset;     // g, 3 per instant, or empty for 0
};

// One trial weight: the GCV score V = N RSS / (N - T)^2, with N = 3 x the frames of positive
// weight, RSS = sum_k w_k |y_k - f|^2, and T = tr(hat matrix) = 3 sum_j W_j [(W + lambda K)^-1]_jj
// the effective number of parameters; the trace comes from the factor's selected inverse.
struct GcvPoint {
  double lambda = 0;
  double score = 0;
  double rss = 0;
  double trace = 0;
  double observations = 0;  // N
};

absl::StatusOr<GcvPoint> EvaluateGcv(const LinearSmoothing& problem, double lambda);

// Minimises V over lambda in [lambda_min, lambda_max]: a grid in log lambda (V has several
// local minima on real motion), then golden-section refinement around the best grid point.
// `cancelled` (optional) is polled per trial. With `run_jobs` (optional; SmoothingOptions'),
// problems of at least kParallelGridInstants instants have the grid's trials, and the
// refinement's first pair, evaluated in two jobs at once; the results are taken in the order of
// the trials, so the choice is the same bit for bit.
struct GcvSearch {
  double lambda_min = 0;
  double lambda_max = 0;
  int grid_points = 25;
  int refinements = 12;
  std::function<bool()> cancelled;
  std::function<void(std::vector<std::function<void()>>)> run_jobs;
};

// Below this many instants a search's trials stay on one thread (a job's half of the grid is
// then under ~0.3 ms, against a pool's hand-over of tens of microseconds).
inline constexpr int64_t kParallelGridInstants = 2048;

absl::StatusOr<GcvPoint> MinimiseGcv(const LinearSmoothing& problem, const GcvSearch& search);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_CROSS_VALIDATION_H_
