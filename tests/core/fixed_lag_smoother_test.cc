// Fixed-lag fairing: exactly-once emission after the lag, optimality of each window with the
// emitted frames as boundary conditions (against the naive reference objective), the batch
// result as the long-lag limit, edge cases of live input, and quality on real data.
#include "core/fixed_lag_smoother.h"

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/reference_objective.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = 180.0 / 3.14159265358979323846;
constexpr double kStep = 1.0 / 128;  // exact in binary, so "10 steps later" is exact too

std::unique_ptr<FixedLagSmoother> Make(const FixedLagOptions& o, bool p = true, bool q = true) {
  absl::StatusOr<std::unique_ptr<FixedLagSmoother>> s =
      FixedLagSmoother::Create(StreamLayout{p, q}, o);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? std::move(*s) : nullptr;
}

FixedLagOptions WithWeights(double alpha, double beta, double lag) {
  FixedLagOptions o;
  o.smoothing.alpha = alpha;
  o.smoothing.beta = beta;
  o.lag_seconds = lag;
  return o;
}

TEST(FixedLagSmootherTest, EmitsEachFrameOnceTheLagHasPassed) {
  Curve c = SyntheticCurve(200, kStep);
  AddNoise(c, 1, 0.002, 0.01);
  auto s = Make(WithWeights(1e-6, 1e-6, 10 * kStep));
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < c.frames(); ++k) {
    ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
    // Frame j is out once frame j + 10 is in, and not before.
    EXPECT_EQ(out.size(), k >= 10 ? k - 9 : 0) << "after frame " << k;
  }
  ASSERT_TRUE(s->Flush(out).ok());
  ASSERT_EQ(out.size(), c.frames());
  for (size_t k = 0; k < out.size(); ++k) EXPECT_EQ(out[k].time, c.time[k]);
  EXPECT_EQ(s->counters().frames_in, 200);
  EXPECT_EQ(s->counters().frames_out, 200);
}

// Frames that arrive together (one message) are one re-solve, and still come out once each,
// in order, as soon as their lag has passed.
TEST(FixedLagSmootherTest, FramesArrivingTogetherAreOneSolve) {
  Curve c = SyntheticCurve(200, kStep);
  AddNoise(c, 6, 0.002, 0.01);
  auto s = Make(WithWeights(1e-6, 1e-6, 10 * kStep));
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < c.frames(); k += 4) {
    std::vector<StreamFrame> arrival;
    for (size_t i = k; i < k + 4; ++i) arrival.push_back(FrameOf(c, i));
    const int64_t solves = s->counters().solves;
    ASSERT_TRUE(s->Push(absl::MakeConstSpan(arrival), out).ok());
    EXPECT_LE(s->counters().solves, solves + 1);
    EXPECT_EQ(out.size(), k + 4 >= 11 ? k + 4 - 10 : 0) << "after frame " << k + 3;
  }
  ASSERT_TRUE(s->Flush(out).ok());
  ASSERT_EQ(out.size(), c.frames());
  for (size_t k = 0; k < out.size(); ++k) EXPECT_EQ(out[k].time, c.time[k]);
  // A bad frame inside an arrival: the frames before it are in and get their solve.
  auto t = Make(WithWeights(1e-6, 1e-6, 2 * kStep));
  out.clear();
  std::vector<StreamFrame> arrival;
  for (size_t i = 0; i < 6; ++i) arrival.push_back(FrameOf(c, i));
  arrival[4].weight = -1;
  EXPECT_THAT(t->Push(absl::MakeConstSpan(arrival), out).message(), HasSubstr("frame 4, field weight"));
  EXPECT_EQ(t->counters().frames_in, 4);
  EXPECT_EQ(out.size(), 2u);  // frames 0 and 1: frame 3 is two steps after frame 1
}

TEST(FixedLagSmootherTest, LagInFramesAndZeroLag) {
  Curve c = SyntheticCurve(50, kStep);
  FixedLagOptions o = WithWeights(1e-6, 1e-6, 0);
  o.lag_frames = 5;
  auto s = Make(o);
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < c.frames(); ++k) {
    ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
    EXPECT_EQ(out.size(), k >= 5 ? k - 4 : 0);
  }
  // Lag 0: a causal smoother, every frame out as it arrives.
  auto causal = Make(WithWeights(1e-6, 1e-6, 0));
  out.clear();
  for (size_t k = 0; k < c.frames(); ++k) {
    ASSERT_TRUE(causal->Push(FrameOf(c, k), out).ok());
    EXPECT_EQ(out.size(), k + 1);
  }
}

// Each window's solution minimises eq. (22) and (23) over its free frames with the two frames
// emitted last held fixed: the reference objective's gradient vanishes there.
TEST(FixedLagSmootherTest, EveryWindowIsOptimalWithTheEmittedFramesAsBoundary) {
  Curve c = SyntheticCurve(60, kStep);
  AddNoise(c, 2, 0.003, 0.02);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> jitter(-0.3 * kStep, 0.3 * kStep);  // uneven steps
  for (size_t k = 1; k < c.frames(); ++k) c.time[k] += jitter(rng);
  const double alpha = 2e-6, beta = 3e-6;
  auto s = Make(WithWeights(alpha, beta, 8 * kStep));
  std::vector<StreamFrame> out;
  int checked = 0;  // (with jitter the lag is met after 7 to 9 frames)
  for (size_t k = 0; k < c.frames(); ++k) {
    ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
    if (out.size() < 2) continue;
    // The window as the reference sees it: the two boundary frames (weight 0: their distance
    // is a constant) and the pending frames with their data.
    Curve window;
    std::vector<double> xp, xq;
    for (size_t e = out.size() - 2; e < out.size(); ++e) {
      window.time.push_back(out[e].time);
      window.weight.push_back(0);
      window.position.insert(window.position.end(), out[e].position.begin(), out[e].position.end());
      window.orientation.insert(window.orientation.end(), out[e].orientation.begin(),
                                out[e].orientation.end());
    }
    xp = window.position;
    xq = window.orientation;
    for (const FixedLagSmoother::Instant& i : s->pending_instants()) {
      const size_t f = window.frames() - 2 + out.size();
      window.time.push_back(c.time[f]);
      window.weight.push_back(1);
      window.position.insert(window.position.end(), &c.position[3 * f], &c.position[3 * f + 3]);
      window.orientation.insert(window.orientation.end(), &c.orientation[4 * f],
                                &c.orientation[4 * f + 4]);
      xp.insert(xp.end(), i.p.begin(), i.p.end());
      xq.insert(xq.end(), i.q.begin(), i.q.end());
    }
    const std::vector<double> gp = FiniteDifferencePositionGradient(window, xp, alpha);
    const std::vector<double> gq = FiniteDifferenceOrientationGradient(window, xq, beta);
    const std::vector<double> gp0 = FiniteDifferencePositionGradient(window, window.position, alpha);
    const std::vector<double> gq0 =
        FiniteDifferenceOrientationGradient(window, window.orientation, beta);
    const std::vector<double> free_gp(gp.begin() + 6, gp.end()), free_gq(gq.begin() + 6, gq.end());
    const std::vector<double> free_gp0(gp0.begin() + 6, gp0.end()),
        free_gq0(gq0.begin() + 6, gq0.end());
    EXPECT_LT(NormOf(free_gp), 1e-6 * NormOf(free_gp0)) << "after frame " << k;
    EXPECT_LT(NormOf(free_gq), 1e-6 * NormOf(free_gq0)) << "after frame " << k;
    ++checked;
  }
  EXPECT_GT(checked, 40);
}

// With a lag longer than the track nothing comes out before the end, and the one window is
// the whole track: the batch result.
TEST(FixedLagSmootherTest, LagBeyondTheTrackIsTheBatchSolve) {
  Curve c = SyntheticCurve(300, 0.01);
  AddNoise(c, 3, 0.002, 0.01);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> jitter(-0.003, 0.003);  // non-uniform arrival times
  for (size_t k = 1; k < c.frames(); ++k) c.time[k] += jitter(rng);
  auto s = Make(WithWeights(1e-5, 2e-5, 100));
  const Curve live = RunStream(*s, c);
  SmoothingOptions batch;
  batch.alpha = 1e-5;
  batch.beta = 2e-5;
  const Curve ref = Smooth(c, batch);
  EXPECT_LT(PositionRmse(live, ref), 1e-12);
  EXPECT_LT(AngleRms(live, ref), 1e-9);
}

TEST(FixedLagSmootherTest, RepeatedTimesMissingFramesAndSignFlips) {
  Curve c = SyntheticCurve(120, 0.01);
  AddNoise(c, 4, 0.002, 0.01);
  c.weight.assign(c.frames(), 1);
  for (size_t k = 30; k < 40; ++k) c.weight[k] = 0;  // a gap of 10 frames
  c.time[61] = c.time[60];                           // two measurements of one instant
  c.weight[0] = 0;                                   // the stream starts with a missing frame
  Curve flipped = c;
  for (size_t k = 0; k < c.frames(); k += 3) {
    for (int d = 0; d < 4; ++d) flipped.orientation[4 * k + d] *= -1;
  }
  auto s = Make(WithWeights(1e-5, 1e-5, 0.05));
  auto t = Make(WithWeights(1e-5, 1e-5, 0.05));
  const Curve out = RunStream(*s, c), out_flipped = RunStream(*t, flipped);
  for (size_t k = 0; k < c.frames(); ++k) {
    for (int d = 0; d < 3; ++d) EXPECT_TRUE(std::isfinite(out.position[3 * k + d]));
    EXPECT_NEAR(out.q(k).norm(), 1, 1e-12);
    EXPECT_LT(AngleBetween(out.q(k), out_flipped.q(k)), 1e-9) << "frame " << k;
    if (k > 0) {
      EXPECT_GE(out.q(k).dot(out.q(k - 1)), 0) << "continuous signs, frame " << k;
    }
  }
  for (int d = 0; d < 3; ++d) EXPECT_EQ(out.position[3 * 60 + d], out.position[3 * 61 + d]);
  // The gap is filled smoothly between its ends.
  EXPECT_LT((Vec3(&out.position[3 * 35]) - Vec3(&c.position[3 * 35])).norm(), 0.02);
}

TEST(FixedLagSmootherTest, FrameRepeatingAnInstantAlreadyOutGetsItsValue) {
  Curve c = SyntheticCurve(20, kStep);
  auto s = Make(WithWeights(1e-6, 1e-6, 0));
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < 10; ++k) ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
  StreamFrame again = FrameOf(c, 9);
  again.position[0] += 1;  // another measurement of the instant just emitted
  ASSERT_TRUE(s->Push(again, out).ok());
  ASSERT_EQ(out.size(), 11u);
  EXPECT_EQ(out[10].position, out[9].position);
  EXPECT_EQ(out[10].time, c.time[9]);
}

TEST(FixedLagSmootherTest, InvalidFramesEndTheStreamOrCountAsMissing) {
  Curve c = SyntheticCurve(40, kStep);
  auto strict = Make(WithWeights(1e-6, 1e-6, 5 * kStep));
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < 20; ++k) ASSERT_TRUE(strict->Push(FrameOf(c, k), out).ok());
  StreamFrame bad = FrameOf(c, 20);
  bad.orientation = {0.5, 0.5, 0.5, 0.1};  // norm 0.87
  const absl::Status s = strict->Push(bad, out);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("frame 20, field orientation"));
  StreamFrame early = FrameOf(c, 20);
  early.time = c.time[3];
  EXPECT_THAT(strict->Push(early, out).message(), HasSubstr("frame 20, field time"));
  EXPECT_EQ(strict->counters().frames_in, 20);  // refused frames change nothing

  FixedLagOptions o = WithWeights(1e-6, 1e-6, 5 * kStep);
  o.invalid_as_missing = true;
  auto lenient = Make(o);
  out.clear();
  for (size_t k = 0; k < c.frames(); ++k) {
    StreamFrame f = FrameOf(c, k);
    if (k == 20) f = bad;
    if (k == 25) f.time = std::nan("");
    if (k == 30) f.position[1] = INFINITY;
    ASSERT_TRUE(lenient->Push(f, out).ok());
  }
  ASSERT_TRUE(lenient->Flush(out).ok());
  ASSERT_EQ(out.size(), c.frames());
  EXPECT_EQ(lenient->counters().invalid_frames, 3);
  EXPECT_TRUE(std::isnan(out[25].time));  // its own timestamp, as sent
  EXPECT_EQ(out[25].position, out[24].position);  // smoothed at the previous instant
  EXPECT_TRUE(std::isfinite(out[30].position[1]));
}

TEST(FixedLagSmootherTest, RefusesBadOptions) {
  FixedLagOptions o;
  o.lag_seconds = -1;
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(),
              HasSubstr("lag_seconds"));
  o = FixedLagOptions();
  o.window_seconds = 0.05;  // shorter than the 0.1 s lag
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(),
              HasSubstr("window_seconds"));
  o = FixedLagOptions();
  o.smoothing.method = Method::kGradientDescent;
  EXPECT_FALSE(FixedLagSmoother::Create({true, true}, o).ok());
  o = FixedLagOptions();
  o.smoothing.alpha = 1;
  o.smoothing.position_cutoff_hz = 2;
  EXPECT_FALSE(FixedLagSmoother::Create({true, true}, o).ok());
  EXPECT_FALSE(FixedLagSmoother::Create({false, false}, FixedLagOptions()).ok());
  // The batch-only choices judge the whole track.
  o = FixedLagOptions();
  o.smoothing.automatic = true;
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(), HasSubstr("automatic"));
  o = FixedLagOptions();
  o.smoothing.robust_loss = RobustLoss::kHuber;
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(),
              HasSubstr("robust_loss"));
  o.smoothing.robust_loss = RobustLoss::kNone;  // least squares is what streams do anyway
  EXPECT_TRUE(FixedLagSmoother::Create({true, true}, o).ok());
  o.smoothing.max_gap_seconds = 1;
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(),
              HasSubstr("max_gap_seconds"));
}

TEST(FixedLagSmootherTest, WindowBoundEmitsEarly) {
  Curve c = SyntheticCurve(100, kStep);
  FixedLagOptions o = WithWeights(1e-6, 1e-6, 0);
  o.lag_frames = 50;
  o.window_seconds = 20 * kStep;
  auto s = Make(o);
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < c.frames(); ++k) {
    ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
    EXPECT_LE(s->pending(), 21);
  }
}

// The quality bar: lag 0.1 s within 15% of the batch result's error to the clean file.
TEST(FixedLagSmootherTest, RealCaptureWithLagOfATenthIsCloseToBatch) {
  const Curve clean = FreiburgXyz();
  Curve noisy = clean;
  AddNoise(noisy, 2026, 0.002, 0.5 / kDeg);
  SmoothingOptions six_hz;  // what a live stream uses when it names no weight
  six_hz.position_cutoff_hz = kDefaultCutoffHz;
  six_hz.orientation_cutoff_hz = kDefaultCutoffHz;
  const Curve batch = Smooth(noisy, six_hz);
  FixedLagOptions o;  // the same default cutoff, lag 0.1 s
  auto s = Make(o);
  const Curve live = RunStream(*s, noisy);
  const double p_batch = PositionRmse(batch, clean), p_live = PositionRmse(live, clean);
  const double a_batch = AngleRms(batch, clean), a_live = AngleRms(live, clean);
  std::printf("RMSE to clean: batch %.3f mm %.3f deg, fixed-lag 0.1 s %.3f mm %.3f deg\n",
              p_batch * 1e3, a_batch * kDeg, p_live * 1e3, a_live * kDeg);
  EXPECT_LT(p_live, 1.15 * p_batch);
  EXPECT_LT(a_live, 1.15 * a_batch);
}

}  // namespace
}  // namespace posefair::testing
