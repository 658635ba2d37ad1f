// The default mode through SmoothTrack: GCV strength and Huber loss are what a request without
// weights gets, a glitch does not drag its neighbours, robustness is nearly free on clean data,
// named weights keep the paper's least squares, and long gaps split the track.
#include "core/batch/internal/adaptive_fairing.h"

#include <cmath>
#include <cstdio>

#include "core/batch/smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

double FrameError(const Curve& a, const Curve& b, size_t k) {
  double s = 0;
  for (int d = 0; d < 3; ++d) s += std::pow(a.position[3 * k + d] - b.position[3 * k + d], 2);
  return std::sqrt(s);
}

TEST(AdaptiveFairingTest, DefaultIsAutomaticAndRobust) {
  const Curve clean = FreiburgXyz();
  Curve noisy = clean;
  AddNoise(noisy, 11, 0.002, 0.5 / kDeg);
  TrackSummary s;
  Smooth(noisy, SmoothingOptions(), &s);
  for (const CurveSummary* c : {&s.position, &s.orientation}) {
    EXPECT_TRUE(c->automatic);
    EXPECT_EQ(c->robust_loss, RobustLoss::kHuber);
    EXPECT_TRUE(c->converged);
    EXPECT_GE(c->rounds, 2);  // a reweighting round at least
    EXPECT_GT(c->gcv_score, 0);
    EXPECT_GT(c->effective_parameters, 6);           // more than a line per axis...
    EXPECT_LT(c->effective_parameters, 3 * 3000 / 2);  // ...far fewer than the data
    EXPECT_GT(c->cutoff_hz, 1);  // freiburg at 100 Hz: a few Hz
    EXPECT_LT(c->cutoff_hz, 10);
    EXPECT_LT(c->energy_after, c->energy_before);
  }
  // sigma is the added noise (2 mm, 0.5 deg per axis) plus the recording's own.
  EXPECT_NEAR(s.position.robust_scale, 0.002, 0.0004);
  EXPECT_NEAR(s.orientation.robust_scale, 0.5 / kDeg, 0.15 / kDeg);
  EXPECT_EQ(s.position.outliers, 0);
}

// The bar: robustness costs under 5% RMSE on glitch-free data.
TEST(AdaptiveFairingTest, RobustLossIsNearlyFreeWithoutGlitches) {
  const Curve clean = FreiburgXyz();
  Curve noisy = clean;
  AddNoise(noisy, 12, 0.002, 0.5 / kDeg);
  SmoothingOptions plain;
  plain.robust_loss = RobustLoss::kNone;
  const Curve robust = Smooth(noisy, SmoothingOptions()), least_squares = Smooth(noisy, plain);
  EXPECT_LT(PositionRmse(robust, clean), 1.05 * PositionRmse(least_squares, clean));
  EXPECT_LT(AngleRms(robust, clean), 1.05 * AngleRms(least_squares, clean));
}

TEST(AdaptiveFairingTest, AGlitchDoesNotDragItsNeighbours) {
  const Curve clean = FreiburgXyz();
  Curve noisy = clean;
  AddNoise(noisy, 13, 0.002, 0.5 / kDeg);
  const size_t glitch = 1500;
  noisy.position[3 * glitch] += 0.05;  // 5 cm
  StoreQuat(noisy.q(glitch) * Exp(Vec3(0, 0, 20 / kDeg)), &noisy.orientation[4 * glitch]);
  TrackSummary s;
  const Curve robust = Smooth(noisy, SmoothingOptions(), &s);
  // Least squares at the same weights: the paper's objective.
  SmoothingOptions plain;
  plain.alpha = s.position.smoothing_weight;
  plain.beta = s.orientation.smoothing_weight;
  const Curve least_squares = Smooth(noisy, plain);
  double robust_worst = 0, plain_worst = 0;
  for (size_t k = glitch - 5; k <= glitch + 5; ++k) {
    robust_worst = std::max(robust_worst, FrameError(robust, clean, k));
    plain_worst = std::max(plain_worst, FrameError(least_squares, clean, k));
  }
  std::printf("worst error within 5 frames of the glitch: least squares %.2f mm, robust %.2f mm\n",
              plain_worst * 1e3, robust_worst * 1e3);
  EXPECT_GT(plain_worst, 0.003);             // least squares is pulled by millimetres...
  EXPECT_LT(robust_worst, plain_worst / 2);  // ...the robust fit far less
  EXPECT_THAT(s.position.first_outliers, ::testing::Contains(static_cast<int64_t>(glitch)));
  EXPECT_THAT(s.orientation.first_outliers, ::testing::Contains(static_cast<int64_t>(glitch)));
  EXPECT_LE(s.position.outliers, 3);
}

TEST(AdaptiveFairingTest, NamedWeightsGetThePapersLeastSquares) {
  Curve noisy = SyntheticCurve(400, 0.01);
  AddNoise(noisy, 14, 0.002, 0.01);
  SmoothingOptions o;
  o.position_cutoff_hz = 5;
  o.beta = 1e-6;
  TrackSummary s;
  Smooth(noisy, o, &s);
  for (const CurveSummary* c : {&s.position, &s.orientation}) {
    EXPECT_FALSE(c->automatic);
    EXPECT_EQ(c->robust_loss, RobustLoss::kNone);
    EXPECT_EQ(c->rounds, 1);
    EXPECT_EQ(c->outliers, 0);
  }
  EXPECT_DOUBLE_EQ(s.orientation.smoothing_weight, 1e-6);
  // Stationary for D + alpha E with the plain weights: the exact solve of eq. (22) / (23). The
  // orientation solver stops at 1e-10 of |grad| at the input (~550 here): 5.5e-8 at most.
  EXPECT_LT(s.position.gradient_norm, 1e-9);
  EXPECT_TRUE(s.orientation.converged) << s.orientation.termination_message;
  EXPECT_LT(s.orientation.gradient_norm, 1e-8);
  // Asking for a loss with named weights: robust at those weights.
  o.robust_loss = RobustLoss::kCauchy;
  Smooth(noisy, o, &s);
  EXPECT_FALSE(s.position.automatic);
  EXPECT_EQ(s.position.robust_loss, RobustLoss::kCauchy);
  EXPECT_GT(s.position.rounds, 1);
  // automatic and a weight contradict each other.
  o.automatic = true;
  std::vector<double> p(noisy.position.size()), q(noisy.orientation.size());
  EXPECT_EQ(SmoothTrack(noisy.view(), o, {absl::MakeSpan(p), absl::MakeSpan(q)}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(AdaptiveFairingTest, LongGapsSplitTheTrackShortOnesAreFilled) {
  // 2 s of data, a 3 s tracking loss (frames with weight 0), 2 s more, at 100 Hz.
  Curve c = SyntheticCurve(700, 0.01);
  AddNoise(c, 15, 0.001, 0.005);
  c.weight.assign(700, 1.0);
  for (size_t k = 200; k < 500; ++k) c.weight[k] = 0;
  for (size_t k = 600; k < 620; ++k) c.weight[k] = 0;  // 0.2 s: filled
  TrackSummary s;
  const Curve out = Smooth(c, SmoothingOptions(), &s);
  EXPECT_EQ(s.pieces, 2);
  EXPECT_EQ(s.unbridged_frames, 300);
  // The energy does not bridge: the first piece is what smoothing it alone gives.
  Curve first = c;
  first.time.resize(200);
  first.position.resize(600);
  first.orientation.resize(800);
  first.weight.resize(200);
  const Curve alone = Smooth(first, SmoothingOptions());
  for (size_t i = 0; i < 600; ++i) ASSERT_EQ(out.position[i], alone.position[i]) << i;
  // Frames in the loss take the nearer piece end.
  for (size_t k = 200; k < 500; ++k) {
    const size_t from = k < 350 ? 199 : 500;
    for (int d = 0; d < 3; ++d) EXPECT_EQ(out.position[3 * k + d], out.position[3 * from + d]) << k;
  }
  // The short gap is filled smoothly: close to the truth it hides.
  const Curve truth = SyntheticCurve(700, 0.01);
  for (size_t k = 600; k < 620; ++k) EXPECT_LT(FrameError(out, truth, k), 0.003) << k;
  // Named weights never split unless asked.
  SmoothingOptions named;
  named.alpha = 1e-6;
  named.beta = 1e-6;
  Smooth(c, named, &s);
  EXPECT_EQ(s.pieces, 1);
  named.max_gap_seconds = 1.0;
  Smooth(c, named, &s);
  EXPECT_EQ(s.pieces, 2);
}

}  // namespace
}  // namespace posefair::testing
