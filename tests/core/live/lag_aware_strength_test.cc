// The lag-aware weight: with a lag beyond the frames the fixed-lag output is the batch output,
// so the batch weight itself is chosen; with a short lag the choice's replayed error is the
// least among the trials (checked against the smoother in fixed_lag_smoother_test).
#include "core/live/internal/lag_aware_strength.h"

#include <vector>

#include "core/numerics/cutoff.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

struct Replay {
  Curve noisy, batch;
  double alpha, beta;
};

Replay Make(unsigned seed) {
  Replay r;
  r.noisy = SyntheticCurve(500, 0.01);
  AddNoise(r.noisy, seed, 0.002, 0.01);
  r.noisy.weight.assign(r.noisy.frames(), 1.0);
  r.alpha = WeightFromCutoff(3, 0.01);
  r.beta = WeightFromCutoff(2, 0.01);
  SmoothingOptions o;
  o.alpha = r.alpha;
  o.beta = r.beta;
  r.batch = Smooth(r.noisy, o);
  return r;
}

TEST(LagAwareStrengthTest, ALagBeyondTheFramesKeepsTheBatchWeight) {
  for (unsigned seed : {1u, 2u}) {
    const Replay r = Make(seed);
    EXPECT_DOUBLE_EQ(LagAwarePositionWeight({r.noisy.time, r.noisy.weight, r.noisy.position,
                                             r.batch.position},
                                            r.alpha, 100, 0.01),
                     r.alpha);
    EXPECT_DOUBLE_EQ(LagAwareOrientationWeight({r.noisy.time, r.noisy.weight,
                                                r.noisy.orientation, r.batch.orientation},
                                               r.beta, 100, 0.01),
                     r.beta);
  }
}

// A causal stream (lag 0) cannot follow a stiff weight's batch output with that weight: the
// choice is softer (a higher cutoff) than the batch one, and a trial cutoff.
TEST(LagAwareStrengthTest, ACausalStreamChoosesASofterTrialWeight) {
  const Replay r = Make(3);
  const double alpha = LagAwarePositionWeight(
      {r.noisy.time, r.noisy.weight, r.noisy.position, r.batch.position}, r.alpha, 0, 0.01);
  const double beta = LagAwareOrientationWeight(
      {r.noisy.time, r.noisy.weight, r.noisy.orientation, r.batch.orientation}, r.beta, 0, 0.01);
  for (const auto& [chosen, batch] : {std::pair{alpha, r.alpha}, std::pair{beta, r.beta}}) {
    EXPECT_LT(chosen, batch);
    const double steps = 4 * std::log2(CutoffFromWeight(chosen, 0.01) /
                                       CutoffFromWeight(batch, 0.01));
    EXPECT_NEAR(steps, std::round(steps), 1e-6) << "not a 2^(1/4) step of the batch cutoff";
    EXPECT_LE(std::round(steps), kLagAwareSteps - 1);
  }
}

}  // namespace
}  // namespace posefair::testing
