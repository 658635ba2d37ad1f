// The core entry point end to end: real motion-capture data, short and one-curve tracks, the
// summary's figures, cancellation, curves run at once, and every file in ../shared/data as it is.
#include "core/batch/smoother.h"

#include <atomic>
#include <cmath>
#include <functional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/batch/internal/orientation_fairing.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

TEST(SmootherTest, RealMotionCaptureWithNoiseComesOutCloser) {
  const Curve clean = FreiburgXyz();
  ASSERT_EQ(clean.frames(), 3000u);
  Curve noisy = clean;
  AddNoise(noisy, 2026, 0.002, 0.5 / kDeg);
  TrackSummary s;
  const Curve out = Smooth(noisy, SmoothingOptions(), &s);  // the default: GCV + Huber
  const double pos_in = PositionRmse(noisy, clean), pos_out = PositionRmse(out, clean);
  const double ang_in = AngleRms(noisy, clean), ang_out = AngleRms(out, clean);
  std::printf("position RMSE %.3f -> %.3f mm, angle RMS %.3f -> %.3f deg\n", pos_in * 1e3,
              pos_out * 1e3, ang_in * kDeg, ang_out * kDeg);
  EXPECT_LT(pos_out, pos_in / 2);
  EXPECT_LT(ang_out, ang_in / 2);
  EXPECT_TRUE(s.orientation.converged);
  EXPECT_TRUE(s.position.converged);
}

TEST(SmootherTest, SummaryFiguresAreConsistent) {
  Curve in = SyntheticCurve(500, 0.01);
  AddNoise(in, 3, 0.002, 0.01);
  SmoothingOptions o;
  o.position_cutoff_hz = 5;
  o.orientation_cutoff_hz = 4;
  TrackSummary s;
  const Curve out = Smooth(in, o, &s);
  EXPECT_EQ(s.frames, 500);
  EXPECT_EQ(s.instants, 500);
  EXPECT_GT(s.solve_seconds, 0);
  for (const CurveSummary* c : {&s.position, &s.orientation}) {
    EXPECT_TRUE(c->present);
    EXPECT_LT(c->energy_after, c->energy_before / 10);
    EXPECT_NEAR(c->objective, c->distance + c->smoothing_weight * c->energy_after,
                1e-12 * c->objective);
    EXPECT_GT(c->rms_correction, 0);
    EXPECT_GE(c->max_correction, c->rms_correction);
    EXPECT_TRUE(c->converged);
    EXPECT_GE(c->iterations, 1);
  }
  EXPECT_NEAR(s.position.cutoff_hz, 5, 1e-9);
  EXPECT_NEAR(s.orientation.cutoff_hz, 4, 1e-9);
  // D is the squared distance the summary's rms correction describes (unit weights).
  EXPECT_NEAR(s.position.distance, 500 * std::pow(s.position.rms_correction, 2),
              1e-9 * s.position.distance);
  EXPECT_NEAR(s.position.rms_correction, PositionRmse(in, out), 1e-15);
  EXPECT_NEAR(s.median_step_seconds, 0.01, 1e-12);
}

// The summary's median step is the median of the steps between instants: frames sharing a time
// are one instant, and a split track reports the whole track's.
TEST(SmootherTest, TheMedianStepIsTheTracksRhythm) {
  Curve in = SyntheticCurve(9, 0.01);
  const double times[] = {0, 0.01, 0.01, 0.03, 0.035, 0.045, 2.0, 2.02, 2.04};
  for (size_t k = 0; k < 9; ++k) in.time[k] = times[k];
  SmoothingOptions o;
  o.max_gap_seconds = 1;
  TrackSummary s;
  Smooth(in, o, &s);
  EXPECT_EQ(s.pieces, 2);
  // Steps between the 8 instants: 0.01 0.02 0.005 0.01 1.955 0.02 0.02; the 4th smallest.
  EXPECT_NEAR(s.median_step_seconds, 0.02, 1e-12);
}

// The sum of the log maps from q to the frames of instant j (weights w, empty for 1): zero at
// the geodesic mean, where D's gradient vanishes.
Vec3 MeanPull(const Curve& in, const Quat& q, size_t begin, size_t end) {
  Vec3 pull = Vec3::Zero();
  for (size_t k = begin; k < end; ++k) {
    const double w = in.weight.empty() ? 1.0 : in.weight[k];
    pull += w * Log(q.conjugate() * in.q(k));
  }
  return pull;
}

// Under 3 instants D is the whole objective: one frame an instant comes back as it is, frames
// sharing an instant get their (weighted) mean, a missing instant its observed neighbour's value,
// with every option set that could solve it, and each curve reports convergence.
TEST(SmootherTest, ShortTracksAreTheOptimumOfTheirDistance) {
  SmoothingOptions named;
  named.alpha = 1;
  named.beta = 1;
  SmoothingOptions robust = named;
  robust.robust_loss = RobustLoss::kHuber;
  SmoothingOptions descent = named;
  descent.method = Method::kGradientDescent;
  for (const SmoothingOptions& o : {SmoothingOptions(), named, robust, descent}) {
    for (int n : {0, 1, 2}) {
      Curve in = SyntheticCurve(n, 0.01);
      AddNoise(in, 4, 0.002, 0.01);
      TrackSummary s;
      const Curve out = Smooth(in, o, &s);
      EXPECT_EQ(out.position, in.position) << n;
      for (size_t k = 0; k < in.frames(); ++k) EXPECT_LT(AngleBetween(out.q(k), in.q(k)), 1e-15);
      if (n == 0) continue;
      EXPECT_TRUE(s.position.converged) << n << " " << s.position.termination_message;
      EXPECT_TRUE(s.orientation.converged) << n << " " << s.orientation.termination_message;
    }
    // Four frames at two distinct times: the last three share an instant and its mean.
    Curve in = SyntheticCurve(4, 0.01);
    AddNoise(in, 5, 0.002, 0.01);
    in.time[3] = in.time[2] = in.time[1];
    in.weight = {1, 1, 3, 2};
    TrackSummary s;
    const Curve out = Smooth(in, o, &s);
    for (int d = 0; d < 3; ++d) {
      EXPECT_DOUBLE_EQ(out.position[d], in.position[d]);
      const double mean =
          (in.position[3 + d] + 3 * in.position[6 + d] + 2 * in.position[9 + d]) / 6;
      for (int k = 1; k < 4; ++k) EXPECT_NEAR(out.position[3 * k + d], mean, 1e-9) << k;
    }
    EXPECT_LT(AngleBetween(out.q(0), in.q(0)), 1e-15);
    for (int k = 2; k < 4; ++k) EXPECT_EQ(out.q(k).coeffs(), out.q(1).coeffs()) << k;
    // Gradient descent stops where D's decrease is below its rounding (NO_PROGRESS).
    const double pull = o.method == Method::kGradientDescent ? 1e-8 : 1e-12;
    EXPECT_LT(MeanPull(in, out.q(1), 1, 4).norm(), pull) << s.orientation.termination_message;
    EXPECT_LT(s.orientation.iterations, 100) << s.orientation.termination_message;
    // A missing instant takes the observed one's value.
    in.weight = {2, 0, 0, 0};
    const Curve filled = Smooth(in, o, &s);
    for (int k = 1; k < 4; ++k) {
      for (int d = 0; d < 3; ++d) EXPECT_DOUBLE_EQ(filled.position[3 * k + d], in.position[d]);
      EXPECT_LT(AngleBetween(filled.q(k), in.q(0)), 1e-15);
    }
  }
}

TEST(SmootherTest, PositionOnlyAndOrientationOnlyTracks) {
  Curve both = SyntheticCurve(200, 0.01);
  AddNoise(both, 5, 0.002, 0.01);
  const Curve out_both = Smooth(both, SmoothingOptions());
  Curve positions = both, orientations = both;
  positions.orientation.clear();
  orientations.position.clear();
  TrackSummary sp, so;
  const Curve out_p = Smooth(positions, SmoothingOptions(), &sp);
  const Curve out_o = Smooth(orientations, SmoothingOptions(), &so);
  EXPECT_EQ(out_p.position, out_both.position);
  EXPECT_EQ(out_o.orientation, out_both.orientation);
  EXPECT_FALSE(sp.orientation.present);
  EXPECT_FALSE(so.position.present);
}

TEST(SmootherTest, CancellationStopsTheSolve) {
  Curve in = SyntheticCurve(2000, 0.01);
  AddNoise(in, 6, 0.002, 0.05);
  SmoothingOptions o;
  std::atomic<int> polls{0};
  o.cancelled = [&polls] { return ++polls > 1; };
  std::vector<double> p(in.position.size()), q(in.orientation.size());
  const absl::StatusOr<TrackSummary> s =
      SmoothTrack(in.view(), o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kCancelled);
}

// A runner that starts each job but the first on a thread of its own, and counts its calls.
struct CountingRunner {
  std::atomic<int> calls{0};
  std::atomic<int> jobs{0};
  std::function<void(std::vector<std::function<void()>>)> Hook() {
    return [this](std::vector<std::function<void()>> batch) {
      ++calls;
      jobs += static_cast<int>(batch.size());
      std::vector<std::thread> threads;
      for (size_t i = 1; i < batch.size(); ++i) threads.emplace_back(batch[i]);
      if (!batch.empty()) batch[0]();
      for (std::thread& t : threads) t.join();
    };
  }
};

// A track smoothed in the default mode one job after another and through a CountingRunner.
struct BothWays {
  Curve sequential, parallel;
  TrackSummary one, two;
  int calls = 0, jobs = 0;
};

BothWays SmoothBothWays(const Curve& in) {
  BothWays r;
  r.sequential = Smooth(in, SmoothingOptions(), &r.one);
  CountingRunner runner;
  SmoothingOptions o;
  o.run_jobs = runner.Hook();
  r.parallel = Smooth(in, o, &r.two);
  r.calls = runner.calls;
  r.jobs = runner.jobs;
  return r;
}

// The default mode through `runner`, cancelled at the fourth poll.
absl::Status CancelledThrough(CountingRunner& runner, const Curve& in) {
  SmoothingOptions o;
  o.run_jobs = runner.Hook();
  std::atomic<int> polls{0};
  o.cancelled = [&polls] { return ++polls > 3; };
  std::vector<double> p(in.position.size()), q(in.orientation.size());
  return SmoothTrack(in.view(), o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)}).status();
}

// The same output and the same choices and figures, bit for bit.
void ExpectTheSame(const BothWays& r) {
  EXPECT_EQ(r.parallel.position, r.sequential.position);
  EXPECT_EQ(r.parallel.orientation, r.sequential.orientation);
  for (auto [a, b] : {std::pair{&r.one.position, &r.two.position},
                      std::pair{&r.one.orientation, &r.two.orientation}}) {
    EXPECT_EQ(a->weight_choice, WeightChoice::kAutomatic);
    EXPECT_EQ(a->smoothing_weight, b->smoothing_weight);
    EXPECT_EQ(a->objective, b->objective);
    EXPECT_EQ(a->rounds, b->rounds);
    EXPECT_EQ(a->iterations, b->iterations);
    EXPECT_EQ(a->outliers, b->outliers);
    EXPECT_EQ(a->first_outliers, b->first_outliers);
    EXPECT_EQ(a->rms_correction, b->rms_correction);
    EXPECT_GT(b->solve_seconds, 0);
  }
}

// The default mode hands the two adaptive curves to run_jobs; run at once they give the same
// output and the same choices, bit for bit, as one after another.
TEST(SmootherTest, AdaptiveCurvesRunAtOnceWithTheSameResult) {
  Curve in = SyntheticCurve(static_cast<int>(2 * kParallelCurveFrames), 0.002);
  AddNoise(in, 11, 0.002, 0.01);
  const BothWays r = SmoothBothWays(in);
  EXPECT_EQ(r.calls, 1);
  EXPECT_EQ(r.jobs, 2);
  ExpectTheSame(r);
}

// A track split at three tracking losses (2 s each) into pieces of 600-2000 frames: the pieces
// go to run_jobs at once (and each its two curves), with the output and the summary bit for bit
// those of one piece after the other. A failure still names a piece.
TEST(SmootherTest, PiecesOfASplitTrackRunAtOnceWithTheSameResult) {
  Curve in = SyntheticCurve(4400, 0.002);
  AddNoise(in, 13, 0.002, 0.01);
  for (size_t k = 0; k < in.frames(); ++k) {
    in.time[k] += 2.0 * ((k >= 600) + (k >= 2600) + (k >= 3400));
  }
  const BothWays r = SmoothBothWays(in);
  EXPECT_EQ(r.two.pieces, 4);
  EXPECT_EQ(r.calls, 5);  // the pieces, then each piece's two curves
  EXPECT_EQ(r.jobs, 4 + 2 * 4);
  ExpectTheSame(r);

  CountingRunner runner;
  const absl::Status s = CancelledThrough(runner, in);
  EXPECT_EQ(s.code(), absl::StatusCode::kCancelled) << s;
  EXPECT_THAT(std::string(s.message()), ::testing::StartsWith("piece ")) << s;
}

// A named plain solve keeps both curves on the calling thread (the positions are a small
// share, and at once they would add to the orientations' peak memory), and so does a piece
// shorter than kParallelCurveFrames; cancellation still ends a parallel solve.
TEST(SmootherTest, OnlyLongAdaptivePiecesUseTheRunner) {
  Curve in = SyntheticCurve(static_cast<int>(2 * kParallelCurveFrames), 0.002);
  AddNoise(in, 12, 0.002, 0.01);
  CountingRunner runner;
  SmoothingOptions named;
  named.position_cutoff_hz = named.orientation_cutoff_hz = 6;
  named.run_jobs = runner.Hook();
  Smooth(in, named);
  SmoothingOptions short_piece;
  short_piece.run_jobs = runner.Hook();
  Smooth(Frames(in, 0, kParallelCurveFrames - 1), short_piece);
  EXPECT_EQ(runner.calls, 0);

  const absl::Status s = CancelledThrough(runner, in);
  EXPECT_EQ(s.code(), absl::StatusCode::kCancelled) << s;
  EXPECT_EQ(runner.calls, 1);
}

// A named solve of kPrefaultInstants instants hands run_jobs its first orientation sweep with a
// job that faults the fresh factor's pages in beside it; the output and the summary are the
// same bit for bit. One instant fewer keeps to the calling thread.
TEST(SmootherTest, ALongNamedSolveFaultsItsFactorInBesideTheFirstSweep) {
  Curve in = SyntheticCurve(static_cast<int>(kPrefaultInstants), 0.001);
  AddNoise(in, 14, 0.002, 0.01);
  SmoothingOptions named;
  named.position_cutoff_hz = named.orientation_cutoff_hz = 6;
  TrackSummary one, two;
  const Curve sequential = Smooth(in, named, &one);
  CountingRunner runner;
  named.run_jobs = runner.Hook();
  const Curve parallel = Smooth(in, named, &two);
  EXPECT_EQ(runner.calls, 1);
  EXPECT_EQ(runner.jobs, 2);
  EXPECT_EQ(parallel.position, sequential.position);
  EXPECT_EQ(parallel.orientation, sequential.orientation);
  EXPECT_EQ(one.orientation.objective, two.orientation.objective);
  EXPECT_EQ(one.orientation.iterations, two.orientation.iterations);

  CountingRunner shorter;
  named.run_jobs = shorter.Hook();
  Smooth(Frames(in, 0, kPrefaultInstants - 1), named);
  EXPECT_EQ(shorter.calls, 0);
}

// A server must stop a cancelled call's solver within 50 ms; a million-frame sweep takes
// ~0.2 s, so the solver polls every 4096 instants, not once per iteration. Counted, not timed:
// a whole solve polls a handful of times per iteration without that, hundreds with it.
TEST(SmootherTest, LongSolvesPollCancellationWithinSweeps) {
  Curve in = SyntheticCurve(1000000, 0.001, false, true);
  AddNoise(in, 8, 0, 0.01);
  for (Method method : {Method::kExact, Method::kGradientDescent}) {
    SmoothingOptions o;
    o.method = method;
    int polls = 0;
    o.cancelled = [&polls] { return ++polls >= 100; };
    std::vector<double> q(in.orientation.size());
    const absl::StatusOr<TrackSummary> s =
        SmoothTrack(in.view(), o, TrackOutput{{}, absl::MakeSpan(q)});
    EXPECT_EQ(s.status().code(), absl::StatusCode::kCancelled);
    EXPECT_GE(polls, 100);
    EXPECT_LE(polls, 102);  // stopped at once, not after more sweeps
  }
}

TEST(SmootherTest, GradientDescentHonoursMaxIterations) {
  Curve in = SyntheticCurve(300, 0.01);
  AddNoise(in, 7, 0.002, 0.01);
  SmoothingOptions o;
  o.method = Method::kGradientDescent;
  o.max_iterations = 50;
  TrackSummary s;
  Smooth(in, o, &s);
  EXPECT_EQ(s.position.iterations, 50);
  EXPECT_FALSE(s.position.converged);
  EXPECT_EQ(s.orientation.iterations, 50);
  EXPECT_FALSE(s.orientation.converged);
  EXPECT_LT(s.orientation.energy_after, s.orientation.energy_before);
}

// Real tracker files as they are: repeated timestamps (fr2_desk), noisy SLAM estimates, 4-digit
// quaternions that are not quite unit. Every frame must come back, finite.
TEST(SmootherTest, EverySharedFileSmoothsAsItIs) {
  for (const char* name :
       {"freiburg1_xyz-groundtruth.txt", "fr2_desk_groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"}) {
    const std::string path = SharedDataPath(name);
    if (path.empty()) {
      GTEST_SKIP() << "../shared/data is not here";
    }
    const Curve in = LoadTum(path);
    ASSERT_GT(in.frames(), 100u) << name;
    TrackSummary s;
    const Curve out = Smooth(in, SmoothingOptions(), &s);
    ASSERT_EQ(out.frames(), in.frames());
    for (double v : out.position) ASSERT_TRUE(std::isfinite(v)) << name;
    for (double v : out.orientation) ASSERT_TRUE(std::isfinite(v)) << name;
    EXPECT_TRUE(s.orientation.converged) << name;
    EXPECT_LT(s.orientation.energy_after, s.orientation.energy_before) << name;
    EXPECT_LT(s.position.energy_after, s.position.energy_before) << name;
    // Frames that share a timestamp share the output.
    for (size_t k = 1; k < in.frames(); ++k) {
      if (in.time[k] == in.time[k - 1]) {
        for (int d = 0; d < 3; ++d) EXPECT_EQ(out.position[3 * k + d], out.position[3 * k - 3 + d]);
      }
    }
    std::printf("%s: %lld frames, %lld instants, %d orientation iterations\n", name,
                static_cast<long long>(s.frames), static_cast<long long>(s.instants),
                s.orientation.iterations);
  }
}

}  // namespace
}  // namespace posefair::testing
