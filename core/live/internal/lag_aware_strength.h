// The lag-aware strength: of weights softer than the batch (GCV) one, the one whose exact
// fixed-lag estimate at the stream's lag comes closest to the batch output on recent frames.
#ifndef POSEFAIR_CORE_LIVE_INTERNAL_LAG_AWARE_STRENGTH_H_
#define POSEFAIR_CORE_LIVE_INTERNAL_LAG_AWARE_STRENGTH_H_

#include <functional>

#include "absl/types/span.h"

namespace posefair {

// A short lag cannot use a stiff weight: the estimate at the end of the data trails curved
// motion. So the weight is chosen by running the fixed-lag estimate itself over the recent
// frames for cutoffs in steps of 2^(1/4) from kLagAwareStiffer steps below the batch weight's
// cutoff (a few seconds' GCV can be too soft itself) to kLagAwareSteps - 1 above it, the
// batch output standing in for the truth (the frames after the first kLagAwareSkip of them
// are compared: the first lack a past).
inline constexpr int kLagAwareStiffer = 2;
inline constexpr int kLagAwareSteps = 9;
inline constexpr double kLagAwareSkip = 0.2;

// The recent frames of one curve: times (non-decreasing), weights, values (3 or 4 per frame),
// and the batch output at the batch weight on them.
struct LagAwareFrames {
  absl::Span<const double> time;
  absl::Span<const double> weight;
  absl::Span<const double> data;
  absl::Span<const double> batch_output;
};

// The chosen weights, given the batch ones (> 0), the lag in seconds and the median step.
// `cancelled`, if set, is polled as the trials replay (every few hundred frames); once it is
// true the trials stop and the weight returned means nothing.
double LagAwarePositionWeight(const LagAwareFrames& frames, double batch_alpha, double lag,
                              double median_step, const std::function<bool()>& cancelled = {});
double LagAwareOrientationWeight(const LagAwareFrames& frames, double batch_beta, double lag,
                                 double median_step,
                                 const std::function<bool()>& cancelled = {});

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_INTERNAL_LAG_AWARE_STRENGTH_H_
