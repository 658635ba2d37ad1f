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
// The median of |N(0, 1)|: median |v . r| = 0.6745 sigma along a unit axis v.
inline constexpr double kHalfNormalMedian = 0.67449;
// The noisiest axis is measured on at most this many residuals (evenly strided): its
// median's sampling error is then ~1%, and a long track's rounds cost no more.
inline constexpr size_t kAxisScaleSamples = 16384;

// The noise scale sigma from residual vectors (3 per frame; frames with base weight 0 ignored):
// the larger of
//  - median |r| / 1.538, the per-axis sigma if the noise is isotropic, and
//  - the noisiest axis's: median |v . r| / 0.6745 along the principal axis v of the residuals'
//    scatter with the largest variance (Huber-weighted, so glitches do not turn it),
// divided by sqrt(1 - T / N) because a fit with T effective parameters out of N observations
// absorbs that share of the noise. 0 if no frame is observed.
// Real trackers' noise is seldom isotropic (a camera's depth axis, an IMU's heading). Any
// zero-mean Gaussian noise whose noisiest axis has deviation s has |r| <= s chi_3, so with
// sigma >= s the outlier rule below keeps its false rate at or under the isotropic one (one
// clean frame in a million). The isotropic estimate alone had made 0.2% of clean frames
// outliers with one axis 3x noisier than the others, and 1.4% with noise along one axis.
double RobustScale(absl::Span<const double> residual, absl::Span<const double> base_weight,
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
