// Fixed-lag fairing: exactly-once emission after the lag, optimality of each window with the
// emitted frames as boundary conditions (against the naive reference objective), the batch
// result as the long-lag limit, edge cases of live input, and quality on real data.
#include "core/live/fixed_lag_smoother.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "core/live/internal/lag_aware_strength.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/internal/timeline.h"
#include "tests/core/live/recursion_cases.h"
#include "tests/support/reference_objective.h"
#include "tests/support/seeded_corruption.h"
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

// The exact fixed-lag estimate: each frame comes out as the batch optimum of every frame
// pushed before it came out (the naive reference, one batch solve per emission), for lags from
// 0 to 0.5 s, on uniform and jittered steps with gaps, repeated instants and sign flips.
TEST(FixedLagSmootherTest, EveryFrameOutIsTheBatchOptimumOfTheFramesSoFar) {
  for (const Steps steps : {Steps::kUniform, Steps::kJittered}) {
    const RecursionCase c = MakeRecursionCase(4, steps, 160);
    const double alpha = 2e-6, beta = 3e-6;  // about 4 Hz
    for (const double lag : {0.0, 3 * kStep, 0.1, 0.5}) {
      auto s = Make(WithWeights(alpha, beta, lag));
      std::vector<StreamFrame> out;
      double worst_p = 0, worst_q = 0;
      for (size_t k = 0; k < c.curve.frames(); ++k) {
        const size_t before = out.size();
        ASSERT_TRUE(s->Push(FrameOf(c.curve, k), out).ok());
        if (out.size() == before) continue;
        const Curve ref = BatchOfFramesSoFar(c.curve, k + 1, alpha, beta);
        for (size_t f = before; f < out.size(); ++f) {
          if (f == before && f > 0 && c.curve.time[f] == c.curve.time[f - 1]) {
            // Another measurement of an instant already out gets the value it went out with.
            EXPECT_EQ(out[f].position, out[f - 1].position);
            continue;
          }
          for (int d = 0; d < 3; ++d) {
            worst_p = std::max(worst_p, std::abs(out[f].position[d] - ref.position[3 * f + d]));
          }
          worst_q = std::max(worst_q, AngleBetween(LoadQuat(out[f].orientation.data()), ref.q(f)));
        }
      }
      ASSERT_TRUE(s->Flush(out).ok());
      EXPECT_EQ(out.size(), c.curve.frames());
      EXPECT_LE(worst_p, 1e-9) << c.name << ", lag " << lag;
      EXPECT_LE(worst_q, 1e-6) << c.name << ", lag " << lag;
    }
  }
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

// A track whose frames all have weight 0 has no optimum (batch refuses it): at the flush, or
// when the pending bound forces frames out before anything was observed, they come out as
// they went in (as the 1-euro filter's do), for any weights; the first observed frame then
// starts the estimate. These had reached the batch initial guess with nothing observed and
// crashed the server.
TEST(FixedLagSmootherTest, FramesOutBeforeAnythingIsObservedComeOutAsSent) {
  const auto missing = [](int k) {
    StreamFrame f;
    f.time = k * kStep;
    f.weight = 0;
    f.position = {0.5 * k, std::nan(""), 1};
    f.orientation = {0, 1, 0, 0};
    return f;
  };
  for (const bool named : {false, true}) {
    const FixedLagOptions base = named ? WithWeights(1e-6, 1e-6, 0.1) : FixedLagOptions();
    for (const int frames : {1, 2, 5}) {
      auto s = Make(base);
      std::vector<StreamFrame> out;
      for (int k = 0; k < frames; ++k) ASSERT_TRUE(s->Push(missing(k), out).ok()) << k;
      ASSERT_TRUE(s->Flush(out).ok());
      ASSERT_EQ(out.size(), static_cast<size_t>(frames));
      for (int k = 0; k < frames; ++k) {
        EXPECT_EQ(out[k].time, missing(k).time);
        EXPECT_EQ(out[k].position[0], missing(k).position[0]);
        EXPECT_TRUE(std::isnan(out[k].position[1]));
        EXPECT_EQ(out[k].orientation, missing(k).orientation);
      }
    }
    FixedLagOptions o = base;
    o.max_pending_frames = 10;
    auto s = Make(o);
    std::vector<StreamFrame> out;
    for (int k = 0; k < 30; ++k) ASSERT_TRUE(s->Push(missing(k), out).ok()) << k;
    EXPECT_EQ(out.size(), 20u);  // all but the bound's 10 are out, as sent
    for (const StreamFrame& f : out) EXPECT_EQ(f.weight, 0);
    const Curve c = SyntheticCurve(60, kStep);
    for (size_t k = 0; k < c.frames(); ++k) {
      StreamFrame f = FrameOf(c, k);
      f.time += 30 * kStep;
      ASSERT_TRUE(s->Push(f, out).ok()) << k;
    }
    ASSERT_TRUE(s->Flush(out).ok());
    ASSERT_EQ(out.size(), 90u);
    for (size_t k = 30; k < out.size(); ++k) {
      EXPECT_TRUE(std::isfinite(out[k].position[1])) << k;
      EXPECT_LT(AngleBetween(LoadQuat(out[k].orientation.data()), c.q(k - 30)), 0.05) << k;
    }
  }
}

// Frames sharing the stream's only instant, flushed (or pushed out by the pending bound)
// before a second one arrives, get the batch's value there: their weighted mean, on the sphere
// the geodesic mean (it had been the highest-weight frame's orientation, 0.54 degrees off).
TEST(FixedLagSmootherTest, FramesSharingTheOnlyInstantComeOutAsTheBatchsMean) {
  Curve c = SyntheticCurve(5, kStep);
  AddNoise(c, 8, 0.002, 0.02);
  for (double& t : c.time) t = c.time[0];
  c.weight = {1, 2, 0, 0.5, 1};
  for (const bool named : {false, true}) {
    const FixedLagOptions o = named ? WithWeights(1e-6, 1e-6, 0.1) : FixedLagOptions();
    auto s = Make(o);
    std::vector<StreamFrame> out;
    for (size_t k = 0; k < c.frames(); ++k) ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok()) << k;
    ASSERT_TRUE(s->Flush(out).ok());
    ASSERT_EQ(out.size(), c.frames());
    const Curve batch = Smooth(c, named ? o.smoothing : SmoothingOptions());
    for (size_t k = 0; k < c.frames(); ++k) {
      for (int d = 0; d < 3; ++d) EXPECT_NEAR(out[k].position[d], batch.position[3 * k + d], 1e-15);
      EXPECT_LT(AngleBetween(LoadQuat(out[k].orientation.data()), batch.q(k)), 1e-12) << k;
    }
  }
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
  o = FixedLagOptions();
  o.smoothing.automatic = true;
  EXPECT_TRUE(FixedLagSmoother::Create({true, true}, o).ok());
  o.smoothing.beta = 1e-6;  // automatic and a named weight
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(), HasSubstr("automatic"));
  // Every robust loss and the gap split serve streams; the resolutions judge a whole track.
  o = FixedLagOptions();
  for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy, RobustLoss::kNone}) {
    o.smoothing.robust_loss = loss;
    EXPECT_TRUE(FixedLagSmoother::Create({true, true}, o).ok());
  }
  o.smoothing.max_gap_seconds = 1;
  EXPECT_TRUE(FixedLagSmoother::Create({true, true}, o).ok());
  o.smoothing.max_gap_seconds = 0;
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(),
              HasSubstr("max_gap_seconds"));
  o = FixedLagOptions();
  o.smoothing.orientation_resolution = 2e-4;  // the robust loss's floor: batch only too
  EXPECT_THAT(FixedLagSmoother::Create({true, true}, o).status().message(),
              HasSubstr("orientation_resolution: batch only"));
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

// Short lags and stiff weights: with only the fixed outputs behind it, each new frame was
// mostly their extrapolation, and that recursion amplified noise (a causal 6 Hz stream came
// out at 8.5 mm RMS from a 3.5 mm input, 1.5 Hz at 30 ms at 317 mm). With the recent past free
// the output stays well below the input's noise.
TEST(FixedLagSmootherTest, ShortLagsAndStiffWeightsStayBelowTheInputNoise) {
  const Curve clean = FreiburgXyz();
  Curve noisy = clean;
  AddNoise(noisy, 2026, 0.002, 0.5 / kDeg);
  const double p_in = PositionRmse(noisy, clean), a_in = AngleRms(noisy, clean);
  struct Case {
    double cutoff_hz, lag;
  };
  for (const Case c : {Case{6, 0}, Case{6, 0.01}, Case{3, 0}, Case{3, 0.03}, Case{2, 0.05},
                       Case{1.5, 0.03}}) {
    FixedLagOptions o;
    o.lag_seconds = c.lag;
    o.smoothing.position_cutoff_hz = o.smoothing.orientation_cutoff_hz = c.cutoff_hz;
    auto s = Make(o);
    const Curve live = RunStream(*s, noisy);
    const double p = PositionRmse(live, clean), a = AngleRms(live, clean);
    std::printf("%.1f Hz, lag %.2f s: %.3f mm %.3f deg (input %.3f mm %.3f deg)\n", c.cutoff_hz,
                c.lag, p * 1e3, a * kDeg, p_in * 1e3, a_in * kDeg);
    EXPECT_LT(a, 0.85 * a_in) << c.cutoff_hz << " Hz, lag " << c.lag;
    if (c.cutoff_hz >= 2) {
      EXPECT_LT(p, 0.85 * p_in) << c.cutoff_hz << " Hz, lag " << c.lag;
    } else {  // 1.5 Hz with 30 ms of look-ahead lags the hand's motion: bounded, not removed
      EXPECT_LT(p, 2 * p_in);
    }
  }
}

// Glitches (a marker swap, a reflection: 1% of frames off by 5 cm / 20 degrees) on a 100 Hz
// motion with 2 mm / 0.5 degree noise: the robust stream (Huber, the default when no weight is
// named) keeps them from coming out at full size, and counts them.
// When the data moves for good (a tracker's relocalisation: 20 cm and 20 degrees at once, at
// 100 Hz), the gate opens once its run of rejected frames spans kGateRunSeconds, and the stream
// follows the new data as least squares does, 5 frames later. Measured from 0.25 s after the
// step, at lags 0 / 30 ms / 0.1 s: 4.2 / 3.1 / 5.5 mm and 2.0 / 1.0 / 0.75 degrees, 10-12
// frames rejected (least squares: 4.2 / 2.3 / 4.3 mm, 1.4 / 0.74 / 0.82 degrees); with the
// gate kept shut 28 / 27 / 8.4 mm, 3.9 / 2.2 / 1.05 degrees, 28-38 frames rejected. A burst of
// glitches shorter than the run is still rejected whole, at any lag (at lag 0 the gate had
// had no prediction: the solve of the newest instant alone left Predict without a second).
TEST(FixedLagSmootherTest, AStepInTheDataOpensTheGate) {
  const Curve clean = SyntheticCurve(600, 0.01);
  constexpr size_t kStep = 300;
  const Vec3 offset(0.2, 0, 0);
  const Quat turn = Exp(Vec3(0, 0, 20 / kDeg));
  Curve moved = clean;
  for (size_t k = kStep; k < moved.frames(); ++k) {
    for (int d = 0; d < 3; ++d) moved.position[3 * k + d] += offset[d];
    StoreQuat(moved.q(k) * turn, &moved.orientation[4 * k]);
  }
  Curve noisy = moved;
  AddNoise(noisy, 21, 0.002, 0.5 / kDeg);
  for (const double lag : {0.0, 0.03, 0.1}) {
    FixedLagOptions o;
    o.lag_seconds = lag;
    int64_t rejected = 0;
    o.weighed = [&](const FrameWeights& w) { rejected += w.rejected; };
    auto s = Make(o);
    const Curve out = RunStream(*s, noisy);
    double worst_p = 0, worst_q = 0;
    for (size_t k = kStep + 25; k < out.frames(); ++k) {
      const Vec3 off = Vec3(&out.position[3 * k]) - Vec3(&moved.position[3 * k]);
      worst_p = std::max(worst_p, off.norm());
      worst_q = std::max(worst_q, AngleBetween(out.q(k), moved.q(k)));
    }
    std::printf("lag %.2f s: %lld rejected, from 0.25 s after the step %.1f mm / %.2f deg\n", lag,
                static_cast<long long>(rejected), worst_p * 1e3, worst_q * kDeg);
    EXPECT_LT(worst_p, 0.007) << "lag " << lag;
    EXPECT_LT(worst_q, 2.5 / kDeg) << "lag " << lag;
    EXPECT_LE(rejected, 15) << "lag " << lag;
  }
  // Three frames of a 5 cm / 20 degree glitch in a row (30 ms) stay under the run: all rejected.
  Curve burst = clean;
  AddNoise(burst, 22, 0.002, 0.5 / kDeg);
  for (size_t k = kStep; k < kStep + 3; ++k) {
    burst.position[3 * k] += 0.05;
    StoreQuat(burst.q(k) * turn, &burst.orientation[4 * k]);
  }
  for (const double lag : {0.0, 0.1}) {
    FixedLagOptions o;
    o.lag_seconds = lag;
    std::set<int64_t> flagged;
    o.weighed = [&](const FrameWeights& w) {
      if (w.rejected) flagged.insert(w.frame);
    };
    auto s = Make(o);
    const Curve out = RunStream(*s, burst);
    for (int64_t k = kStep; k < static_cast<int64_t>(kStep) + 3; ++k) {
      EXPECT_EQ(flagged.count(k), 1u) << "lag " << lag << " frame " << k;
      EXPECT_LT(std::abs(out.position[3 * k] - clean.position[3 * k]), 0.025) << k;
      EXPECT_LT(AngleBetween(out.q(k), clean.q(k)), 10 / kDeg) << k;
    }
  }
}

TEST(FixedLagSmootherTest, RobustStreamsRejectGlitches) {
  const Curve clean = SyntheticCurve(3000, 0.01);
  Curve noisy = clean;
  AddNoise(noisy, 11, 0.002, 0.5 / kDeg);
  std::mt19937 rng(12);
  std::uniform_int_distribution<size_t> pick(50, noisy.frames() - 1);
  std::uniform_real_distribution<double> sign(-1, 1);
  const size_t glitches = noisy.frames() / 100;
  std::set<int64_t> glitched;
  for (size_t g = 0; g < glitches; ++g) {
    const size_t k = pick(rng);
    glitched.insert(static_cast<int64_t>(k));
    Vec3 dir(sign(rng), sign(rng), sign(rng));
    dir.normalize();
    for (int d = 0; d < 3; ++d) noisy.position[3 * k + d] += 0.05 * dir[d];
    StoreQuat(noisy.q(k) * Exp((20 / kDeg) * dir), &noisy.orientation[4 * k]);
  }
  for (const double lag : {0.03, 0.1}) {
    FixedLagOptions o;
    o.lag_seconds = lag;
    o.smoothing.position_cutoff_hz = o.smoothing.orientation_cutoff_hz = 4;
    o.smoothing.robust_loss = RobustLoss::kNone;
    auto plain = Make(o);
    const Curve plain_out = RunStream(*plain, noisy);
    o.smoothing.robust_loss = RobustLoss::kHuber;
    std::vector<int64_t> flagged;  // the frames weighed as rejected, in order
    o.weighed = [&](const FrameWeights& w) {
      if (w.rejected) flagged.push_back(w.frame);
    };
    auto robust = Make(o);
    const Curve robust_out = RunStream(*robust, noisy);
    EXPECT_EQ(static_cast<int64_t>(flagged.size()), robust->counters().rejected_frames);
    const auto caught = std::count_if(flagged.begin(), flagged.end(),
                                      [&](int64_t k) { return glitched.count(k) > 0; });
    EXPECT_GE(caught, static_cast<std::ptrdiff_t>(glitched.size() * 9 / 10))
        << "of " << glitched.size() << " glitches, " << flagged.size() << " frames flagged";
    const double p_ratio = PositionRmse(robust_out, clean) / PositionRmse(plain_out, clean);
    const double q_ratio = AngleRms(robust_out, clean) / AngleRms(plain_out, clean);
    std::printf("lag %.2f s: plain %.3f mm %.3f deg, robust %.3f mm %.3f deg, %lld rejected of %zu\n",
                lag, PositionRmse(plain_out, clean) * 1e3, AngleRms(plain_out, clean) * kDeg,
                PositionRmse(robust_out, clean) * 1e3, AngleRms(robust_out, clean) * kDeg,
                static_cast<long long>(robust->counters().rejected_frames), glitches);
    EXPECT_LE(p_ratio, 0.70) << "lag " << lag;
    EXPECT_LE(q_ratio, 0.70) << "lag " << lag;
    EXPECT_GE(robust->counters().rejected_frames, static_cast<int64_t>(glitches * 9 / 10));
    EXPECT_EQ(plain->counters().rejected_frames, 0);
  }
  // No weight named: Huber.
  FixedLagOptions defaults;
  auto s = Make(defaults);
  RunStream(*s, noisy);
  EXPECT_GE(s->counters().rejected_frames, static_cast<int64_t>(glitches * 9 / 10));
}

// Noise along one axis (heading, 0.3 degrees) on a steady turn, the default stream: no clean
// frame is rejected, over eight seeds and a stream started mid-motion, while a 20 degree glitch
// about another axis still is. The isotropic scale (median distance / 1.538) was 0.44 of the
// noise's there, and 2-8 clean frames of each 300 were rejected.
TEST(FixedLagSmootherTest, HeadingNoiseIsNotTakenForGlitches) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, 1);
    Curve turn = SyntheticCurve(300, 0.01);
    for (int k = 0; k < 300; ++k) {
      const double t = 0.01 * k;
      const double p[3] = {std::sin(t), 0.5, 1};
      for (int d = 0; d < 3; ++d) turn.position[3 * k + d] = p[d] + 0.002 * noise(rng);
      StoreQuat(Exp(Vec3(0, 0, t + 0.005 * noise(rng))), &turn.orientation[4 * k]);
    }
    StoreQuat(turn.q(250) * Exp(Vec3(20 / kDeg, 0, 0)), &turn.orientation[4 * 250]);
    for (const size_t start : {size_t{0}, size_t{180}}) {
      std::vector<int64_t> rejected;
      FixedLagOptions o;
      o.weighed = [&](const FrameWeights& w) {
        if (w.rejected) rejected.push_back(w.frame + static_cast<int64_t>(start));
      };
      auto s = Make(o);
      RunStream(*s, Frames(turn, start, 300));
      EXPECT_THAT(rejected, ::testing::ElementsAre(250)) << "seed " << seed << " from " << start;
    }
  }
}

// The gate's prediction is refreshed within a long arrival (kRobustRefreshInstants): at 1 kHz,
// messages of 1000 frames with a 5 cm glitch every 97th frame have every glitch rejected and no
// clean frame, as one frame a message does (extrapolating from the solve before the message,
// 27 of the 104 were).
TEST(FixedLagSmootherTest, GlitchesInLongMessagesAreRejectedToo) {
  Curve head = SyntheticCurve(12000, 0.001);
  AddNoise(head, 22, 0.002, 0.01);
  std::set<int64_t> glitched;
  for (size_t k = 2000; k < head.frames(); k += 97) {
    head.position[3 * k] += 0.05;
    glitched.insert(static_cast<int64_t>(k));
  }
  for (const size_t per_message : {size_t{1}, size_t{1000}}) {
    FixedLagOptions o;
    o.lag_seconds = 0.05;
    o.smoothing.position_cutoff_hz = o.smoothing.orientation_cutoff_hz = 6;
    o.smoothing.robust_loss = RobustLoss::kHuber;
    int64_t caught = 0, clean = 0;
    o.weighed = [&](const FrameWeights& w) {
      if (w.rejected) ++(glitched.count(w.frame) > 0 ? caught : clean);
    };
    auto s = Make(o);
    std::vector<size_t> arrivals(2000, 1);  // one at a time first, for the scale
    for (size_t k = 2000; k < head.frames(); k += per_message) arrivals.push_back(per_message);
    RunStream(*s, head, arrivals);
    EXPECT_EQ(caught, static_cast<int64_t>(glitched.size())) << per_message << " a message";
    EXPECT_EQ(clean, 0) << per_message << " a message";
  }
}

// A real capture with gaps (fr2_desk's ground truth drops frames) and 1% glitches of 5 cm / 20
// degrees, the default stream (lag-aware strength, Huber): no glitch comes out at anything like
// its size. After a gap nothing is due for a lag and no solve runs, so the instants arriving
// then must start at the prediction, not their data (OrientationRecursion::AddFrame): a dozen
// at their data at once made the passes diverge and a glitch come out at 19.6 degrees.
TEST(FixedLagSmootherTest, GlitchesInACaptureWithGapsNeverComeOutAtFullSize) {
  const std::string path = SharedDataPath("fr2_desk_groundtruth.txt");
  if (path.empty()) GTEST_SKIP() << "../shared/data/fr2_desk_groundtruth.txt not here";
  const Curve clean = Frames(LoadTum(path), 0, 6000);
  Curve noisy = clean;  // posefair_stream_bench's case: 2 mm / 0.5 degrees, 1% glitches
  AddFrameNoise(noisy.position, noisy.orientation, 0.002, 0.5 / kDeg);
  AddGlitches(noisy.position, noisy.orientation);
  FixedLagOptions o;
  o.lag_seconds = 0.1;
  auto s = Make(o);
  const Curve out = RunStream(*s, noisy);
  double worst = 0;
  size_t at = 0;
  for (size_t k = 0; k < out.frames(); ++k) {
    const double e = AngleBetween(out.q(k), clean.q(k));
    if (e > worst) worst = e, at = k;
  }
  EXPECT_LT(worst, 5 / kDeg) << "frame " << at << " is " << worst * kDeg << " degrees off";
  EXPECT_LT(AngleRms(out, clean), AngleRms(noisy, clean));
}

// How far the frames out are from the batch optimum of the frames so far (the naive reference,
// a batch solve per check), streaming the first `pushed` frames of c with options o: over the
// frames out at the pushes `check` picks (given the push and the first frame out at it). With a
// robust loss the reference is the batch optimum at the weights the stream's gate gave each
// frame on arrival (FixedLagOptions::weighed), one solve per curve.
struct AgainstBatch {
  double angle = 0;  // the largest, radians, at frame angle_at
  size_t angle_at = 0;
  double position = 0;  // the largest per axis, m
};

// Frames [0, frames) of c with the weights w (one per frame), least squares at alpha, beta.
Curve BatchAtWeights(const Curve& c, size_t frames, const std::vector<double>& w, double alpha,
                     double beta, std::optional<double> max_gap) {
  Curve weighted = Frames(c, 0, frames);
  weighted.weight.assign(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(frames));
  return BatchOfFramesSoFar(weighted, frames, alpha, beta, max_gap);
}

AgainstBatch CompareWithBatch(const Curve& c, size_t pushed, FixedLagOptions o,
                              const std::function<bool(size_t, size_t)>& check) {
  const bool robust = o.smoothing.robust_loss.has_value() &&
                      *o.smoothing.robust_loss != RobustLoss::kNone;
  std::vector<double> position_weight, orientation_weight;
  o.weighed = [&](const FrameWeights& w) {
    EXPECT_EQ(w.frame, static_cast<int64_t>(position_weight.size()));
    position_weight.push_back(w.position);
    orientation_weight.push_back(w.orientation);
  };
  const double alpha = *o.smoothing.alpha, beta = *o.smoothing.beta;
  const std::optional<double> gap = o.smoothing.max_gap_seconds;
  auto s = Make(o);
  std::vector<StreamFrame> out;
  AgainstBatch worst;
  for (size_t k = 0; k <= pushed; ++k) {  // the last round flushes
    const size_t before = out.size();
    if (k == pushed) {
      EXPECT_TRUE(s->Flush(out).ok());
      if (!check(k - 1, before)) break;
    } else {
      EXPECT_TRUE(s->Push(FrameOf(c, k), out).ok()) << "frame " << k;
      if (out.size() == before || !check(k, before)) continue;
    }
    const size_t so_far = std::min(k + 1, pushed);
    const Curve ref_q = robust ? BatchAtWeights(c, so_far, orientation_weight, alpha, beta, gap)
                               : BatchOfFramesSoFar(c, so_far, alpha, beta, gap);
    const Curve ref_p =
        robust ? BatchAtWeights(c, so_far, position_weight, alpha, beta, gap) : ref_q;
    for (size_t f = before; f < out.size(); ++f) {
      const double e = AngleBetween(LoadQuat(out[f].orientation.data()), ref_q.q(f));
      if (e > worst.angle) worst.angle = e, worst.angle_at = f;
      for (int d = 0; d < 3; ++d) {
        worst.position =
            std::max(worst.position, std::abs(out[f].position[d] - ref_p.position[3 * f + d]));
      }
    }
  }
  EXPECT_EQ(out.size(), pushed);
  EXPECT_EQ(position_weight.size(), pushed);  // every frame weighed once
  return worst;
}

AgainstBatch CompareWithBatch(const Curve& c, size_t pushed, double alpha, double beta,
                              double lag, const std::function<bool(size_t, size_t)>& check) {
  return CompareWithBatch(c, pushed, WithWeights(alpha, beta, lag), check);
}

// The same capture by least squares at stiff weights (beta 1e-3 to 3e-2: ~0.9 to ~0.3 Hz at its
// ~300 Hz): the glitches after its gaps are linearised at their data, and the undamped
// Gauss-Newton step from there turned instants by tens of radians (frames came out 160 degrees
// off, and a failed solve put out a glitch at full size). With the trust radius
// (kMaxStepRadians) the frames out there are the batch optimum of the frames so far.
TEST(FixedLagSmootherTest, GlitchesAfterGapsAtStiffWeightsAreStillTheBatchOptimum) {
  const std::string path = SharedDataPath("fr2_desk_groundtruth.txt");
  if (path.empty()) GTEST_SKIP() << "../shared/data/fr2_desk_groundtruth.txt not here";
  const Curve clean = Frames(LoadTum(path), 0, 6000);
  Curve noisy = clean;  // the bench's case, as above
  AddFrameNoise(noisy.position, noisy.orientation, 0.002, 0.5 / kDeg);
  AddGlitches(noisy.position, noisy.orientation);
  const double alpha = 1e-4;
  const size_t kPushed = 5300;  // past the second gap
  // Around the glitches that had diverged: after the two gaps (frames 2950-2970 and
  // 5225-5250), and one that a trust radius of 0.5 rad left unconverged at 3e-2 (2005-2025).
  const auto near_glitch = [](size_t, size_t first_out) {
    return (first_out >= 2005 && first_out < 2025) || (first_out >= 2950 && first_out < 2970) ||
           (first_out >= 5225 && first_out < 5250);
  };
  for (const double beta : {1e-3, 3e-3, 1e-2, 3e-2}) {
    const AgainstBatch worst = CompareWithBatch(noisy, kPushed, alpha, beta, 0.1, near_glitch);
    EXPECT_LE(worst.angle, 1e-6) << "beta " << beta << ": frame " << worst.angle_at << " is "
                                 << worst.angle << " rad from the batch optimum so far";
  }
}

// A steady turn (1 rad/s about a tilted axis at 100 Hz, heading noise of 0.3 degrees): the
// curve the default mode's and the lag-aware strength's stiffest choices are made for.
Curve SteadyTurn(int frames, Curve* truth = nullptr) {
  Curve turn = SyntheticCurve(frames, 0.01);
  if (truth) *truth = turn;
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 0; k < frames; ++k) {
    const double t = turn.time[k];
    if (truth) StoreQuat(Exp(Vec3(0.3 * t, 0, t)), &truth->orientation[4 * k]);
    StoreQuat(Exp(Vec3(0.3 * t, 0, t + 0.005 * noise(rng))), &turn.orientation[4 * k]);
    for (int d = 0; d < 3; ++d) {
      turn.position[3 * k + d] = 0.1 * (d + 1) * t + 0.002 * noise(rng);
      if (truth) truth->position[3 * k + d] = 0.1 * (d + 1) * t;
    }
  }
  return turn;
}

// Orientations at 0.03 Hz (beta/h^4 ~ 1e11) move as one long stretch: once the relinearisation
// passes narrowed their check to the newest instants, the older stretch went stale and the
// passes diverged (a frame came out 2.42 rad off the batch optimum of the frames so far). A pass
// whose largest delta does not shrink now checks every instant again. Under 2e-3 cutoff cycles
// a step, the stress streams' bound (1e-5 rad); positions at 6 Hz.
TEST(FixedLagSmootherTest, AVeryStiffWeightOnASteadyTurnIsStillTheBatchOptimum) {
  const Curve turn = SteadyTurn(300);
  const AgainstBatch worst = CompareWithBatch(
      turn, turn.frames(), WeightFromCutoff(6, 0.01), WeightFromCutoff(0.0283, 0.01), 0.1,
      [](size_t k, size_t) { return k % 25 == 24; });
  EXPECT_LE(worst.angle, 1e-5) << "frame " << worst.angle_at;
  EXPECT_LE(worst.position, 1e-9);
}

// The same weight with every frame due at the end (a lag longer than the stream): the first
// solve is from the data, which the bounded passes did not bring to the optimum at this
// stiffness (0.58 rad off). It starts again at the batch optimum of the frames so far.
TEST(FixedLagSmootherTest, AFirstSolveFromTheDataAtAVeryStiffWeightIsTheBatchOptimum) {
  const Curve turn = Frames(SteadyTurn(300), 0, 90);
  const double weight = WeightFromCutoff(0.0283, 0.01);
  auto s = Make(WithWeights(weight, weight, 1000));
  const Curve live = RunStream(*s, turn);
  const Curve batch = BatchOfFramesSoFar(turn, turn.frames(), weight, weight);
  double worst = 0;
  for (size_t k = 0; k < turn.frames(); ++k) {
    worst = std::max(worst, AngleBetween(live.q(k), batch.q(k)));
  }
  EXPECT_LE(worst, 1e-6);
}

// The default stream on 30 s of the steady turn: the lag-aware strength goes stiff (~0.05 Hz),
// and each choice rebuilds the recursions from 20 s of frames. From the chordal start of those
// the passes diverged (deltas of 1e23 rad) and frames came out up to pi off for seconds after
// each choice; the rebuild now starts at the batch optimum of the kept frames.
TEST(FixedLagSmootherTest, ADefaultStreamFollowsALongSteadyTurn) {
  Curve truth;
  const Curve turn = SteadyTurn(3000, &truth);
  auto s = Make(FixedLagOptions());
  const Curve live = RunStream(*s, turn);
  double worst = 0;
  for (size_t k = 0; k < turn.frames(); ++k) {
    worst = std::max(worst, AngleBetween(live.q(k), truth.q(k)));
  }
  EXPECT_GE(s->tunings(), 5);
  EXPECT_LT(AngleRms(live, truth), 0.2 * AngleRms(turn, truth));
  EXPECT_LT(worst, 0.01);
}

// Fast spins (constant rate about one axis, 0.3 degrees of noise on every axis at 100 Hz),
// where the lag-aware strength goes to the stiff end. At 6 rad/s the seams of the
// relinearisation passes made them diverge at ~0.025 Hz: the gate then took the estimate's
// drift for glitches and rejected 108 clean frames, 0.55 rad off (16.7x the input's error);
// now the seam shrinks with (cutoff h)^2. At 25 rad/s (0.25 rad a step) the passes did not
// converge at all (least squares 16x the input's error); the solve then takes the batch
// optimum of the frames so far.
TEST(FixedLagSmootherTest, FastSpinsStayOnTheSpin) {
  for (const double rate : {6.0, 25.0}) {
    Curve spin = SyntheticCurve(1000, 0.01), truth = spin;
    std::mt19937 rng(2);
    std::normal_distribution<double> noise(0, 0.005);
    for (size_t k = 0; k < spin.frames(); ++k) {
      StoreQuat(Exp(Vec3(0, 0, rate * spin.time[k])), &truth.orientation[4 * k]);
      StoreQuat(truth.q(k) * Exp(Vec3(noise(rng), noise(rng), noise(rng))),
                &spin.orientation[4 * k]);
    }
    for (const RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kNone}) {
      FixedLagOptions o;
      o.smoothing.robust_loss = loss;
      auto s = Make(o);
      const Curve live = RunStream(*s, spin);
      const double ratio = AngleRms(live, truth) / AngleRms(spin, truth);
      std::printf("%.0f rad/s, %s: %.3f of the input's error, %lld rejected\n", rate,
                  loss == RobustLoss::kNone ? "least squares" : "Huber", ratio,
                  static_cast<long long>(s->counters().rejected_frames));
      EXPECT_LT(ratio, rate < 10 ? 0.3 : 0.8) << rate << " rad/s";
      EXPECT_EQ(s->counters().rejected_frames, 0) << rate << " rad/s";
    }
  }
}

// A seeded stress stream: an 8 s head-like track at 100, 240, 500 or 1000 Hz (by seed) with
// jittered steps, optionally a gap of 0.05-1.55 s every ~0.5 s, 1% of frames turned 0.1-0.5
// rad off and 5% sign flips, streamed by least squares at a lag of 0-0.5 s (by seed); the
// seed also draws the orientation cutoff (0.3-12 Hz), the turn rate and the noise.
struct StressStream {
  Curve curve;
  double step = 0;
  double orientation_cutoff_hz = 0;
  double lag = 0;
};

StressStream MakeStressStream(unsigned seed, bool gaps) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  std::normal_distribution<double> normal(0, 1);
  StressStream g;
  g.step = 1 / std::vector<double>{100, 240, 500, 1000}[seed % 4];
  g.lag = std::vector<double>{0, 0.01, 0.05, 0.1, 0.3, 0.5}[(seed / 4) % 6];
  g.orientation_cutoff_hz = 0.3 * std::pow(40.0, uniform(rng));
  const double speed = 0.3 + 2 * uniform(rng);
  const double noise = (0.2 + uniform(rng)) / 57.3;
  Curve& c = g.curve;
  double t = 0;
  for (int k = 0; k < static_cast<int>(std::lround(8 / g.step)); ++k) {
    t += g.step * (1 + 0.3 * (uniform(rng) - 0.5));
    const double u1 = uniform(rng), u2 = uniform(rng);
    if (gaps && u1 < 2 * g.step) t += 0.05 + 1.5 * u2;
    c.time.push_back(t);
    const double n1 = normal(rng), n2 = normal(rng), n3 = normal(rng);
    Quat x = Exp(Vec3(0.8 * std::sin(0.9 * speed * t), 0.5 * std::cos(1.3 * speed * t),
                      0.6 * speed * t)) *
             Exp(noise * Vec3(n1, n2, n3));
    if (uniform(rng) < 0.01) {
      const double size = 0.1 + 0.4 * uniform(rng);
      const double a = normal(rng), b = normal(rng), d = normal(rng);
      x = x * Exp(Vec3(a, b, d).normalized() * size);
    }
    if (uniform(rng) < 0.05) x.coeffs() = -x.coeffs();
    const double a = normal(rng), b = normal(rng), d = normal(rng);
    for (double v : {std::sin(t) + 0.002 * a, 0.5 * t + 0.002 * b, 1.0 + 0.002 * d}) {
      c.position.push_back(v);
    }
    for (double v : {x.w(), x.x(), x.y(), x.z()}) c.orientation.push_back(v);
  }
  return g;
}

// The stream against the batch at every 37th push (the naive reference costs a batch solve each),
// by least squares or with the robust loss `robust`.
AgainstBatch CompareWithBatch(const StressStream& g, RobustLoss robust = RobustLoss::kNone) {
  FixedLagOptions o = WithWeights(WeightFromCutoff(4, g.step),
                                  WeightFromCutoff(g.orientation_cutoff_hz, g.step), g.lag);
  o.smoothing.robust_loss = robust;
  return CompareWithBatch(g.curve, g.curve.frames(), o,
                          [](size_t push, size_t) { return push % 37 == 0; });
}

// Seed 7 draws ~0.7 Hz, a stiff weight at 1 kHz, at a 10 ms lag. A glitch within the track's
// rhythm used to start at its data, and the Gauss-Newton steps from its kink crawled into the
// work bound: a frame came out 0.7 rad off. It starts at the prediction now
// (kPredictedStepRatio).
TEST(FixedLagSmootherTest, GlitchesAtAStiffWeightAtAHighRateAreStillTheBatchOptimum) {
  const StressStream g = MakeStressStream(7, true);
  const AgainstBatch worst = CompareWithBatch(g);
  EXPECT_LE(worst.angle, 1e-6) << g.orientation_cutoff_hz << " Hz: frame " << worst.angle_at
                               << " is " << worst.angle
                               << " rad from the batch optimum of the frames so far";
}

// Sixteen stress streams, with and without gaps: every frame checked is the batch optimum of
// the frames so far, within 1e-6 rad while the cutoff is at least 2e-3 cycles a step; below
// that the bound is 1e-5. There the relinearisation rule's error grows (RelinearizationRule:
// 1.1e-6 at 0.37 Hz / 240 Hz, 4.4e-8 at half the threshold), and the batch reference itself
// stops short: at 0.39 Hz / 1 kHz (beta/h^4 ~ 3e10) the stream is 4.0e-6 rad from it at every
// lag, yet the recursion's whole estimate has the lower objective (123.806691494 against
// 123.806691512); the batch stops at its rounding floor however tight the tolerance.
class StressStreamTest : public ::testing::TestWithParam<std::tuple<unsigned, bool>> {};

TEST_P(StressStreamTest, EveryFrameCheckedIsTheBatchOptimum) {
  const auto [seed, gaps] = GetParam();
  const StressStream g = MakeStressStream(seed, gaps);
  const AgainstBatch worst = CompareWithBatch(g);
  const double bound = g.orientation_cutoff_hz * g.step >= 2e-3 ? 1e-6 : 1e-5;
  EXPECT_LE(worst.angle, bound) << "seed " << seed << (gaps ? " with" : " without") << " gaps, "
                                << g.orientation_cutoff_hz << " Hz at " << 1 / g.step
                                << " Hz, lag " << g.lag << " s: frame " << worst.angle_at
                                << " is " << worst.angle << " rad off";
}

INSTANTIATE_TEST_SUITE_P(Seeds, StressStreamTest,
                         ::testing::Combine(::testing::Range(1u, 17u), ::testing::Bool()));

// The same streams with the robust loss (Huber, the default for streams naming no weight): the
// gate fixes each frame's weight on arrival, and every frame checked is the batch optimum of the
// frames so far at those weights, per curve, within the same bounds.
class RobustStressStreamTest : public StressStreamTest {};

TEST_P(RobustStressStreamTest, EveryFrameCheckedIsTheBatchOptimumAtTheGatesWeights) {
  const auto [seed, gaps] = GetParam();
  const StressStream g = MakeStressStream(seed, gaps);
  const AgainstBatch worst = CompareWithBatch(g, RobustLoss::kHuber);
  const double bound = g.orientation_cutoff_hz * g.step >= 2e-3 ? 1e-6 : 1e-5;
  EXPECT_LE(worst.angle, bound) << "seed " << seed << (gaps ? " with" : " without") << " gaps, "
                                << g.orientation_cutoff_hz << " Hz at " << 1 / g.step
                                << " Hz, lag " << g.lag << " s: frame " << worst.angle_at
                                << " is " << worst.angle << " rad off";
  EXPECT_LE(worst.position, 1e-9) << "seed " << seed;
}

INSTANTIATE_TEST_SUITE_P(Seeds, RobustStressStreamTest,
                         ::testing::Combine(::testing::Range(1u, 17u), ::testing::Bool()));

// A track that starts with long gaps (5 frames, 0.9 s, 2 frames, 1 s, then 500 Hz) at a stiff
// weight (0.9 Hz): among its first instants a pivot failed by rounding (2 ms steps beside
// second-long gaps), those rows were not damped, the solve reported no optimum, and so did
// every solve after it: the stream put out its data. Each frame out is now the batch optimum
// of the frames so far.
TEST(FixedLagSmootherTest, ATrackStartingWithLongGapsIsSmoothedFromItsFirstFrames) {
  Curve c;
  std::mt19937 rng(10);
  std::normal_distribution<double> noise(0, 0.5 / kDeg);
  double t = 0;
  for (int k = 0; k < 1500; ++k) {
    t += k == 5 ? 0.9 : k == 7 ? 1.0 : 0.002;
    c.time.push_back(t);
    const Quat x = Exp(Vec3(0.8 * std::sin(1.5 * t), 0.5 * std::cos(2 * t), t)) *
                   Exp(Vec3(noise(rng), noise(rng), noise(rng)));
    for (double v : {std::sin(t), 0.5 * t, 1.0}) c.position.push_back(v);
    for (double v : {x.w(), x.x(), x.y(), x.z()}) c.orientation.push_back(v);
  }
  const AgainstBatch worst =
      CompareWithBatch(c, c.frames(), WeightFromCutoff(4, 0.002), WeightFromCutoff(0.9, 0.002),
                       0.05, [](size_t push, size_t) { return push <= 100 || push % 50 == 0; });
  EXPECT_LE(worst.position, 1e-9);
  EXPECT_LE(worst.angle, 1e-6) << "frame " << worst.angle_at << " is " << worst.angle
                               << " rad from the batch optimum of the frames so far";
}

// A motion with tracking losses: frames of the loss pushed as missing (weight 0, NaN values),
// or not pushed at all. Losses [0, 80), [200, 300) and [820, 900) are missing frames (0.62 and
// 0.78 s), [420, 520) has no frames, [600, 640) is a shorter gap the energy bridges (0.31 s);
// after the second loss the subject is 0.3 m and 30 degrees away.
Curve WithTrackingLosses() {
  Curve base = SyntheticCurve(900, kStep);
  AddNoise(base, 5, 0.002, 0.5 / kDeg);
  const Quat turn(Eigen::AngleAxisd(30 / kDeg, Vec3::UnitZ()));
  Curve c;
  for (size_t k = 0; k < base.frames(); ++k) {
    if (k >= 420 && k < 520) continue;
    Curve f = Frames(base, k, k + 1);
    if (k >= 300) {
      f.position[0] += 0.3;
      const Quat q = turn * f.q(0);
      f.orientation = {q.w(), q.x(), q.y(), q.z()};
    }
    const bool lost = k < 80 || (k >= 200 && k < 300) || (k >= 600 && k < 640) || k >= 820;
    if (lost) f.position[1] = std::numeric_limits<double>::quiet_NaN();
    c.time.push_back(f.time[0]);
    c.weight.push_back(lost ? 0 : 1);
    c.position.insert(c.position.end(), f.position.begin(), f.position.end());
    c.orientation.insert(c.orientation.end(), f.orientation.begin(), f.orientation.end());
  }
  return c;
}

// A tracking loss sent as frames of weight 0 (0.5-1 s at 50-100 Hz), bridged: the missing
// instants have no data to settle them, and their values follow both ends of the loss while
// the data after it comes in. With the settle depth counted in instants, the recursion stopped
// checking (and dropped) instants inside the loss, its exact rows there became indefinite and
// the frames of the loss came out up to 3 rad off; it counts observed instants now. And with a
// lag reaching into the loss (the 8 Hz cases), the oldest instants asked for were kept and
// checked without the observed end before the loss: they are anchored to it now.
TEST(FixedLagSmootherTest, ALossOfMissingFramesIsStillTheBatchOptimum) {
  using Case = std::tuple<double, double, double, double>;  // rate, cutoff, loss, lag
  for (const auto& [rate, cutoff, loss, lag] :
       {Case{50, 4, 0.52, 0.45}, Case{100, 4, 0.52, 0.45}, Case{100, 4, 1.0, 0.45},
        Case{100, 2, 1.0, 0.1}, Case{50, 8, 0.52, 0.45}, Case{100, 8, 0.52, 0.45}}) {
    Curve c = SyntheticCurve(static_cast<int>(6 * rate), 1 / rate);
    AddNoise(c, 3, 0.002, 0.01);
    c.weight.assign(c.frames(), 1);
    for (size_t k = 0; k < c.frames(); ++k) {
      if (c.time[k] >= 2 && c.time[k] < 2 + loss) c.weight[k] = 0;
    }
    const double w = WeightFromCutoff(cutoff, 1 / rate);
    const AgainstBatch worst =
        CompareWithBatch(c, c.frames(), w, w, lag, [](size_t, size_t) { return true; });
    EXPECT_LE(worst.position, 1e-9);
    EXPECT_LE(worst.angle, 1e-6) << rate << " Hz, " << cutoff << " Hz cutoff, a loss of " << loss
                                 << " s, lag " << lag << " s: frame " << worst.angle_at << " is "
                                 << worst.angle << " rad from the batch optimum so far";
  }
}

// Random streams with tracking losses (30-500 Hz, jittered steps, repeated instants, weights
// 0.1-2, sign flips, missing frames, runs of missing frames and dropped spans of 0.3-1.8 s),
// split at a max gap of 0.1-0.9 s, lags 0-0.5 s and in frames, cutoffs 1-9 Hz: every 7th push
// and the flush against the batch optimum of the frames so far with the batch's split. At lag
// 0 a frame repeating an instant already out takes that value (never revised), so instants
// repeat only with a lag. This sweep found the two faults of losses of missing frames above
// (frames 1-3 rad off), and frames 10-30 instants into a loss still open 1.4e-6 to 7.7e-6 rad
// off in 6 of 300 streams: an extrapolation of the observed end, whose error it multiplies,
// until the relinearisation rule tightened with the loss (WithinOpenLoss; worst of 300 now
// 7.4e-7); and positions in a loss still open 1.2e-9 to 3.1e-8 m off in 6 of 300, live and
// batch both solving through the missing instants' rows, until both took the open end's line
// (docs/method.md, "Open ends"; worst now 1.7e-12 m).
TEST(FixedLagSmootherTest, RandomStreamsWithTrackingLossesAreTheBatchOptimum) {
  for (unsigned seed = 0; seed < 300; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    const double rate = std::exp(std::log(30.0) + u(rng) * std::log(500.0 / 30));
    const double h = 1 / rate;
    const double lag = u(rng) < 0.2 ? 0 : 0.5 * u(rng);
    FixedLagOptions o = WithWeights(WeightFromCutoff(1 + 8 * u(rng), h),
                                    WeightFromCutoff(1 + 8 * u(rng), h), lag);
    o.lag_frames = u(rng) < 0.7 ? 0 : static_cast<int>(20 * u(rng));
    o.smoothing.max_gap_seconds = 0.1 + 0.8 * u(rng);
    const bool repeats = lag > 0 || o.lag_frames > 0;
    const int n = 300 + static_cast<int>(400 * u(rng));
    Curve base = SyntheticCurve(n, h);
    AddNoise(base, seed, 0.002, 0.01);
    Curve c;
    double t = 0, loss_until = -1;
    for (int k = 0; k < n; ++k) {
      const double r = u(rng);
      t += r < 0.03 && k > 0 && repeats ? 0
           : r < 0.04                   ? 0.3 + 1.5 * u(rng)
                                        : (0.85 + 0.3 * u(rng)) * h;
      if (u(rng) < 0.01) loss_until = t + 2 * u(rng);
      const double w = t < loss_until || u(rng) < 0.05 ? 0 : u(rng) < 0.1 ? 0.1 + 2 * u(rng) : 1;
      Quat q = base.q(k);
      if (u(rng) < 0.05) q.coeffs() *= -1;
      c.time.push_back(t);
      c.weight.push_back(w);
      c.position.insert(c.position.end(), &base.position[3 * k], &base.position[3 * k + 3]);
      for (double v : {q.w(), q.x(), q.y(), q.z()}) c.orientation.push_back(v);
    }
    const AgainstBatch worst =
        CompareWithBatch(c, c.frames(), o, [](size_t push, size_t) { return push % 7 == 0; });
    EXPECT_LE(worst.position, 1e-9) << "seed " << seed;
    EXPECT_LE(worst.angle, 1e-6) << "seed " << seed << ": frame " << worst.angle_at << " is "
                                 << worst.angle << " rad from the batch optimum so far";
  }
}

// Streams split at tracking losses as batch tracks do (max gap 0.5 s here): every frame out,
// at each push and at the flush, is the batch optimum of the frames so far with the batch's
// split, frames in a loss at the nearer end, for lags from 0 to 0.5 s and a lag in frames.
TEST(FixedLagSmootherTest, TrackingLossesSplitTheStreamAsTheySplitATrack) {
  const Curve c = WithTrackingLosses();
  for (const auto& [lag, lag_frames] : std::vector<std::pair<double, int>>{
           {0.0, 0}, {0.05, 0}, {0.05, 12}, {0.2, 0}, {0.5, 0}}) {
    FixedLagOptions o = WithWeights(WeightFromCutoff(4, kStep), WeightFromCutoff(2, kStep), lag);
    o.lag_frames = lag_frames;
    o.smoothing.max_gap_seconds = 0.5;
    const AgainstBatch worst = CompareWithBatch(c, c.frames(), o, [](size_t, size_t) {
      return true;
    });
    EXPECT_LE(worst.position, 1e-9) << "lag " << lag << " s, " << lag_frames << " frames";
    EXPECT_LE(worst.angle, 1e-6) << "lag " << lag << " s, " << lag_frames << " frames: frame "
                                 << worst.angle_at << " is " << worst.angle << " rad off";
  }
}

// The default stream across a 2 s tracking loss (longer than its 1 s max gap) after which the
// subject is 0.3 m and 30 degrees away: the frames after it start a new piece, so none is
// taken for a glitch (5 to 8 were, judged against an extrapolation across the loss), and they
// come out well inside the noise.
TEST(FixedLagSmootherTest, ADefaultStreamStartsAfreshAfterATrackingLoss) {
  Curve truth = SyntheticCurve(1200, 0.01);
  const Quat turn(Eigen::AngleAxisd(30 / kDeg, Vec3::UnitZ()));
  for (size_t k = 500; k < truth.frames(); ++k) {  // frames [500, 700) are lost
    truth.position[3 * k] += 0.3;
    const Quat q = turn * truth.q(k);
    std::copy_n(std::array<double, 4>{q.w(), q.x(), q.y(), q.z()}.data(), 4,
                &truth.orientation[4 * k]);
  }
  Curve seen = Frames(truth, 0, 500), after = Frames(truth, 700, truth.frames());
  seen.time.insert(seen.time.end(), after.time.begin(), after.time.end());
  seen.position.insert(seen.position.end(), after.position.begin(), after.position.end());
  seen.orientation.insert(seen.orientation.end(), after.orientation.begin(),
                          after.orientation.end());
  truth = seen;
  Curve noisy = truth;
  AddNoise(noisy, 3, 0.002, 0.5 / kDeg);
  FixedLagOptions o;
  int64_t rejected = 0;
  o.weighed = [&](const FrameWeights& w) { rejected += w.rejected; };
  auto s = Make(o);
  const Curve out = RunStream(*s, noisy);
  EXPECT_EQ(rejected, 0);
  EXPECT_EQ(s->counters().tracking_losses, 1);
  const size_t n = out.frames();
  EXPECT_LT(PositionRmse(Frames(out, 500, n), Frames(truth, 500, n)),
            0.5 * PositionRmse(Frames(noisy, 500, n), Frames(truth, 500, n)));
  EXPECT_LT(AngleRms(Frames(out, 500, n), Frames(truth, 500, n)),
            0.5 * AngleRms(Frames(noisy, 500, n), Frames(truth, 500, n)));
}

// Clean data (an animation curve): the estimate needs no relinearisation beyond the first
// solves, so each solve is one or two passes.
TEST(FixedLagSmootherTest, CleanDataNeedsFewPasses) {
  Curve clean;  // a turn at a constant rate while swaying: nothing for the energy to remove
  for (int k = 0; k < 300; ++k) {
    const double t = 0.01 * k;
    clean.time.push_back(t);
    for (double v : {std::sin(t), 0.5, 1.0}) clean.position.push_back(v);
    for (double v : {std::cos(t / 2), 0.0, 0.0, std::sin(t / 2)}) clean.orientation.push_back(v);
  }
  for (const double cutoff : {2.0, 6.0, 15.0}) {
    FixedLagOptions o;
    o.smoothing.position_cutoff_hz = o.smoothing.orientation_cutoff_hz = cutoff;
    auto s = Make(o);
    const Curve out = RunStream(*s, clean);
    const StreamCounters& c = s->counters();
    EXPECT_LE(c.iterations, 3 * c.solves) << cutoff << " Hz";
    EXPECT_LT(AngleRms(out, clean), 1e-6) << cutoff << " Hz";
  }
}

// A very stiff weight (a cutoff of ~0.05 Hz: seconds of memory) still streams every frame, and
// the estimate stays the batch one.
TEST(FixedLagSmootherTest, AVeryStiffWeightStreamsEveryFrame) {
  Curve c = SyntheticCurve(600, kStep, true, false);  // positions: the test stays fast
  AddNoise(c, 5, 0.002, 0);
  auto s = Make(WithWeights(100, 100, 0.01), true, false);
  const Curve out = RunStream(*s, c);
  ASSERT_EQ(out.frames(), c.frames());
  SmoothingOptions batch;
  batch.alpha = 100;
  const Curve ref = Smooth(c, batch);
  // The last frame out saw every frame: it is the batch solve's last frame.
  const size_t last = c.frames() - 1;
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(out.position[3 * last + d], ref.position[3 * last + d], 1e-9);
}

// The lag-aware weight's claim, checked through the public smoother: on `frames`, of the trial
// cutoffs (the GCV one and steps of 2^(1/4) around it, as lag_aware_strength.h), `chosen` gives the
// fixed-lag output closest to the batch (GCV) output (kLagAwareStiffer steps below it tried too).
// Returns whether chosen is a trial.
bool IsTheClosestTrial(const Curve& frames, double gcv_weight, double chosen, double lag,
                       bool position) {
  SmoothingOptions at_gcv;
  at_gcv.robust_loss = RobustLoss::kNone;
  (position ? at_gcv.alpha : at_gcv.beta) = gcv_weight;
  const Curve target = Smooth(frames, at_gcv);
  const double h = Timeline(frames.time).MedianStep();
  const size_t skip = static_cast<size_t>(kLagAwareSkip * frames.frames());
  double best = 1e300, chosen_error = -1;
  for (int i = -kLagAwareStiffer; i < kLagAwareSteps; ++i) {
    const double w = i == 0 ? gcv_weight
                            : WeightFromCutoff(CutoffFromWeight(gcv_weight, h) * std::pow(2.0, i / 4.0), h);
    FixedLagOptions o;
    o.lag_seconds = lag;
    o.smoothing.robust_loss = RobustLoss::kNone;
    (position ? o.smoothing.alpha : o.smoothing.beta) = w;
    auto s = Make(o, position, !position);
    const Curve out = RunStream(*s, frames);
    const Curve a = Frames(out, skip, frames.frames()), b = Frames(target, skip, frames.frames());
    const double e = position ? PositionRmse(a, b) : AngleRms(a, b);
    best = std::min(best, e);
    if (std::abs(w - chosen) <= 1e-9 * chosen) chosen_error = e;
  }
  EXPECT_GE(chosen_error, 0) << "the chosen weight is not a trial";
  EXPECT_LE(chosen_error, best * (1 + 1e-6)) << (position ? "positions" : "orientations");
  return chosen_error >= 0;
}

// Automatic strength live: the 6 Hz default until 2 s have arrived, then the lag-aware weights
// chosen on the frames so far (of cutoffs at and above the GCV ones, the closest fixed-lag
// output to the batch output; checked through the public smoother at the first choice), then
// again every 5 s on the last 5 s, each taking effect 0.25 s of stream time after its last
// frame (made in the background meanwhile); every frame still comes out once.
TEST(FixedLagSmootherTest, AutomaticStrengthIsTheLagAwareChoiceOnTheRecentFrames) {
  Curve c = FreiburgXyz();  // 100 Hz, 30 s
  AddNoise(c, 77, 0.002, 0.5 / kDeg);
  FixedLagOptions o;
  o.smoothing.automatic = true;
  auto s = Make(o);
  SmoothingOptions batch;
  batch.automatic = true;
  batch.robust_loss = RobustLoss::kNone;
  std::vector<StreamFrame> out;
  const double t0 = c.time[0];
  // The schedule: a choice starts at the first frame 2 s (and the stream's offset) in, then 5 s
  // after the last start, and takes effect at the first frame 0.25 s after its start.
  std::vector<size_t> started_at, tuned_at;
  const double offset = ChoiceOffset(FrameOf(c, 0));
  double due = t0 + kLiveTuneFirstSeconds + offset;
  std::optional<double> effect;
  for (size_t k = 0; k < c.frames(); ++k) {
    ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
    const bool takes_effect = effect && c.time[k] >= *effect - 1e-6;
    if (takes_effect) effect.reset();
    if (c.time[k] >= due - 1e-6) {
      started_at.push_back(k);
      due = c.time[k] + kLiveTuneEverySeconds;
      effect = c.time[k] + kLiveTuneApplySeconds;
    }
    if (!takes_effect) {
      ASSERT_EQ(s->tunings(), static_cast<int64_t>(tuned_at.size())) << "frame " << k;
      continue;
    }
    ASSERT_EQ(s->tunings(), static_cast<int64_t>(tuned_at.size() + 1)) << "frame " << k;
    tuned_at.push_back(k);
    // The frames the choice saw: those of the 5 s (all so far at the first choice) up to its
    // start.
    const size_t end = started_at.back();
    size_t begin = 0;
    while (c.time[end] - c.time[begin] > kLiveTuneHistorySeconds) ++begin;
    TrackSummary summary;
    const Curve seen = Frames(c, begin, end + 1);
    Smooth(seen, batch, &summary);
    if (tuned_at.size() == 1) {
      IsTheClosestTrial(seen, summary.position.smoothing_weight, *s->alpha(), o.lag_seconds, true);
      IsTheClosestTrial(seen, summary.orientation.smoothing_weight, *s->beta(), o.lag_seconds,
                        false);
    }
  }
  ASSERT_TRUE(s->Flush(out).ok());
  EXPECT_EQ(out.size(), c.frames());
  // At 2 s and the offset, then every 5 s of the 30 s track.
  ASSERT_GE(tuned_at.size(), 5u);
  EXPECT_NEAR(c.time[tuned_at[0]] - t0, kLiveTuneFirstSeconds + offset + kLiveTuneApplySeconds,
              0.02);
  for (size_t i = 1; i < tuned_at.size(); ++i) {
    EXPECT_NEAR(c.time[tuned_at[i]] - c.time[tuned_at[i - 1]], kLiveTuneEverySeconds, 0.02);
  }
}

// How far the frames out of a default stream on c are from the batch optimum of the frames
// from estimated_from_frame() on, at the stream's weights and its gate's: at every push in the
// 0.4 s after a choice takes effect, and every 16th otherwise. Counts the checked pushes and
// the choices.
struct AfterChoices {
  double position = 0, angle = 0;
  int checked = 0;
  int64_t tunings = 0;
};

AfterChoices CompareAfterChoices(const Curve& c, double lag = 0.1) {
  std::vector<double> position_weight, orientation_weight;
  FixedLagOptions o;
  o.lag_seconds = lag;
  o.weighed = [&](const FrameWeights& w) {
    position_weight.push_back(w.position);
    orientation_weight.push_back(w.orientation);
  };
  const bool has_p = !c.position.empty(), has_q = !c.orientation.empty();
  auto s = Make(o, has_p, has_q);
  std::vector<StreamFrame> out;
  AfterChoices worst;
  double tuned_at = -1;
  for (size_t k = 0; k < c.frames(); ++k) {
    const size_t before = out.size();
    EXPECT_TRUE(s->Push(FrameOf(c, k), out).ok()) << "frame " << k;
    if (s->tunings() != worst.tunings) worst.tunings = s->tunings(), tuned_at = c.time[k];
    const bool after_choice = worst.tunings > 0 && c.time[k] - tuned_at < 0.4;
    if (out.size() == before || !(after_choice || k % 16 == 0) || !s->alpha()) continue;
    // Frames out before a split (at the push that ends a tracking loss) are not of this piece.
    const size_t from = static_cast<size_t>(s->estimated_from_frame());
    const Curve kept = Frames(c, from, k + 1);
    const std::vector<double> wp(position_weight.begin() + from, position_weight.end());
    const std::vector<double> wq(orientation_weight.begin() + from, orientation_weight.end());
    const Curve ref_p = BatchAtWeights(kept, kept.frames(), wp, *s->alpha(), *s->beta(), {});
    const Curve ref_q = BatchAtWeights(kept, kept.frames(), wq, *s->alpha(), *s->beta(), {});
    for (size_t f = std::max(before, from); f < out.size(); ++f) {
      const size_t local = f - from;
      if (has_q) {
        worst.angle = std::max(
            worst.angle, AngleBetween(LoadQuat(out[f].orientation.data()), ref_q.q(local)));
      }
      for (int d = 0; d < 3 && has_p; ++d) {
        worst.position = std::max(worst.position,
                                  std::abs(out[f].position[d] - ref_p.position[3 * local + d]));
      }
    }
    ++worst.checked;
  }
  return worst;
}

// A choice takes effect with the recursions its thread built from the frames kept as it
// started, given the frames since: the frames out after it are the batch optimum of the frames
// kept at the new weights (1% glitches, Huber). Where the stream splits at a tracking loss
// between a choice's start and its effect, the recursions it built (of frames before the loss)
// are not taken: the estimate starts again from the frames after the loss.
TEST(FixedLagSmootherTest, AChoiceTakesEffectAtTheBatchOptimumOfTheFramesKept) {
  Curve c = SyntheticCurve(1800, kStep);  // 14 s: choices 2, 7 and 12 s in (and the offset)
  AddNoise(c, 41, 0.002, 0.5 / kDeg);
  AddGlitches(c.position, c.orientation);
  const AfterChoices plain = CompareAfterChoices(c);
  EXPECT_GE(plain.tunings, 3);
  EXPECT_GT(plain.checked, 150);
  EXPECT_LE(plain.position, 1e-9);
  EXPECT_LE(plain.angle, 1e-6);
  // A 1.3 s loss (the default max gap is 1 s) right after the frame the first choice starts
  // at (2 s and the offset), so that every frame since its start is after the loss when it
  // takes effect.
  const double start = kLiveTuneFirstSeconds + ChoiceOffset(FrameOf(c, 0));
  size_t a = 0, b = 0;
  while (c.time[a] - c.time[0] < start) ++a;
  ++a;
  while (c.time[b] - c.time[0] < start + 1.3) ++b;
  Curve lost = Frames(c, 0, a);
  const Curve rest = Frames(c, b, c.frames());
  lost.time.insert(lost.time.end(), rest.time.begin(), rest.time.end());
  lost.position.insert(lost.position.end(), rest.position.begin(), rest.position.end());
  lost.orientation.insert(lost.orientation.end(), rest.orientation.begin(), rest.orientation.end());
  const AfterChoices split = CompareAfterChoices(lost);
  EXPECT_GE(split.tunings, 2);
  EXPECT_LE(split.position, 1e-9);
  EXPECT_LE(split.angle, 1e-6);
  // One curve alone, with no lag and a long one.
  for (const bool position : {true, false}) {
    Curve one = SyntheticCurve(1800, kStep, position, !position);
    AddNoise(one, 43, 0.002, 0.5 / kDeg);
    for (const double lag : {0.0, 0.5}) {
      const AfterChoices alone = CompareAfterChoices(one, lag);
      EXPECT_GE(alone.tunings, 3);
      EXPECT_LE(alone.position, 1e-9) << "lag " << lag;
      EXPECT_LE(alone.angle, 1e-6) << "lag " << lag;
    }
  }
}

// A stream that ends, or is cancelled, while a choice is being made: every frame still comes
// out once with the weights it had (flush), a cancelled stream ends CANCELLED, and a smoother
// destroyed mid-choice waits for its thread (no use after free under ASan and TSan).
TEST(FixedLagSmootherTest, AChoiceUnderWayEndsWithTheStream) {
  Curve c = FreiburgXyz();
  AddNoise(c, 5, 0.002, 0.5 / kDeg);
  const double t0 = c.time[0];
  // The first frame 0.05 s after the choice's start: it has started, not taken effect.
  const double start = kLiveTuneFirstSeconds + ChoiceOffset(FrameOf(c, 0));
  size_t started = 0;
  while (c.time[started] - t0 < start + 0.05) ++started;
  FixedLagOptions o;
  o.smoothing.automatic = true;
  {
    auto s = Make(o);
    std::vector<StreamFrame> out;
    for (size_t k = 0; k <= started; ++k) ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
    const std::optional<double> alpha = s->alpha();
    ASSERT_TRUE(s->Flush(out).ok());
    EXPECT_EQ(out.size(), started + 1);
    EXPECT_EQ(s->tunings(), 0);
    EXPECT_EQ(s->alpha(), alpha);
  }
  {
    bool cancel = false;
    o.smoothing.cancelled = [&cancel] { return cancel; };
    auto s = Make(o);
    std::vector<StreamFrame> out;
    absl::Status status;
    for (size_t k = 0; k < c.frames() && status.ok(); ++k) {
      if (k == started) cancel = true;
      status = s->Push(FrameOf(c, k), out);
    }
    EXPECT_EQ(status.code(), absl::StatusCode::kCancelled);
    EXPECT_EQ(s->tunings(), 0);
  }
  {
    o.smoothing.cancelled = nullptr;
    auto s = Make(o);
    std::vector<StreamFrame> out;
    for (size_t k = 0; k <= started; ++k) ASSERT_TRUE(s->Push(FrameOf(c, k), out).ok());
  }  // destroyed with its choice under way
}

// Where the 6 Hz default is wrong for the data (heavy noise wants a stiffer weight), the live
// automatic strength does clearly better once it has chosen, and it costs nothing where 6 Hz
// is about right.
TEST(FixedLagSmootherTest, AutomaticStrengthBeatsTheDefaultWhereItIsWrong) {
  const Curve clean = FreiburgXyz();
  const size_t from = 250;  // after the first choice at 2 s
  const Curve truth = Frames(clean, from, clean.frames());
  for (const double noise : {0.008, 0.002}) {
    Curve noisy = clean;
    AddNoise(noisy, 2027, noise, noise * 250 / kDeg);  // 2 mm with 0.5 degrees
    FixedLagOptions automatic;
    automatic.smoothing.automatic = true;
    FixedLagOptions six;
    six.smoothing.position_cutoff_hz = six.smoothing.orientation_cutoff_hz = 6;
    auto a = Make(six);
    auto b = Make(automatic);
    const Curve six_hz = Frames(RunStream(*a, noisy), from, clean.frames());
    const Curve chosen = Frames(RunStream(*b, noisy), from, clean.frames());
    const double p6 = PositionRmse(six_hz, truth), pa = PositionRmse(chosen, truth);
    const double a6 = AngleRms(six_hz, truth), aa = AngleRms(chosen, truth);
    std::printf("noise %.0f mm: live 6 Hz %.3f mm %.3f deg, automatic %.3f mm %.3f deg\n",
                noise * 1e3, p6 * 1e3, a6 * kDeg, pa * 1e3, aa * kDeg);
    if (noise > 0.005) {
      EXPECT_LT(pa, 0.8 * p6);
      EXPECT_LT(aa, 0.8 * a6);
    } else {
      EXPECT_LT(pa, 1.02 * p6);
      EXPECT_LT(aa, 1.02 * a6);
    }
  }
}

}  // namespace
}  // namespace posefair::testing
