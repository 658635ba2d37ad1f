// Robust distance terms by iteratively reweighted least squares: Huber or Cauchy weights from
// each frame's residual length, scaled by the residuals' median, so a glitch cannot drag a fit.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_ROBUST_LOSS_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_ROBUST_LOSS_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "core/batch/options.h"

namespace posefair {

// Tuning constants in units of the noise's per-axis standard deviation sigma. For isotropic
// Gaussian noise |r| / sigma follows a chi distribution with 3 degrees of freedom: 5% of
// clean frames lie beyond 2.8 sigma and one in a million beyond 5.6.
inline constexpr double kHuberThreshold = 2.8;
inline constexpr double kCauchyThreshold = 2.8;
// The median of the chi distribution with 3 degrees of freedom: median |r| = 1.538 sigma.
inline constexpr double kChi3Median = 1.5382;

// sigma from residual lengths (one per frame; frames with base weight 0 ignored) as
// median |r| / 1.538, divided by sqrt(1 - T / N) because a fit with T effective parameters out
// of N observations absorbs that share of the noise. 0 if no frame is observed.
double RobustScale(absl::Span<const double> residual_length, absl::Span<const double> base_weight,
                   double trace_fraction);

struct RobustWeights {
  // base weight x IRLS factor psi(r) / r per frame (base weight 1 where base is empty).
  std::vector<double> weight;
  // Frames whose factor fell below 1/2: the ones treated as outliers, in order.
  std::vector<int64_t> outliers;
};

// The residual length beyond which the loss at least halves a frame's weight: the outlier
// rule. Huber: psi(r)/r = c/r < 1/2 beyond 2c; Cauchy: 1/(1 + r^2/c^2) < 1/2 beyond c, with
// c = threshold x sigma. 0 for kNone or sigma = 0 (no frame is an outlier then).
double OutlierThreshold(RobustLoss loss, double sigma);

// The IRLS factor psi(r) / r of one residual length at noise scale sigma; 1 for sigma = 0.
// `loss` must not be kNone.
double RobustFactor(RobustLoss loss, double residual_length, double sigma);

// IRLS weights for one round; `loss` must not be kNone. A scale of 0 (a noise-free fit)
// leaves every factor 1.
RobustWeights ReweightFrames(RobustLoss loss, absl::Span<const double> residual_length,
                             absl::Span<const double> base_weight, double sigma);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_ROBUST_LOSS_H_
