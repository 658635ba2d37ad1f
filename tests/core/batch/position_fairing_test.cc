// Eq. (22) solved exactly: optimality against an independent objective, agreement with the
// paper's gradient descent, invariances, limits, non-uniform steps, gaps and repeated times.
#include "core/batch/internal/position_fairing.h"

#include <cmath>
#include <random>

#include "core/batch/smoother.h"
#include "core/numerics/internal/timeline.h"
#include "gtest/gtest.h"
#include "tests/support/reference_objective.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

SmoothingOptions Alpha(double alpha) {
  SmoothingOptions o;
  o.alpha = alpha;
  return o;
}

// A noisy position track with jittered (non-uniform) steps and some down-weighted frames.
Curve NoisyTrack(int n, bool jitter, unsigned seed) {
  Curve c = SyntheticCurve(n, 0.01, true, false);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.004, 0.004);
  if (jitter) {
    for (int k = 1; k < n; ++k) c.time[k] = c.time[k - 1] + 0.01 + u(rng);
  }
  AddNoise(c, seed, 0.002, 0);
  return c;
}

void ExpectOptimal(const Curve& in, const Curve& out, double alpha) {
  const std::vector<double> g_out =
      FiniteDifferencePositionGradient(in, out.position, alpha);
  const std::vector<double> g_in = FiniteDifferencePositionGradient(in, in.position, alpha);
  EXPECT_LE(NormOf(g_out), 1e-7 * NormOf(g_in));
  // No small random perturbation lowers the objective.
  const double f = ReferencePositionObjective(in, out.position, alpha);
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 1e-6);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x = out.position;
    for (double& v : x) v += g(rng);
    EXPECT_GE(ReferencePositionObjective(in, x, alpha), f * (1 - 1e-14)) << trial;
  }
}

TEST(PositionFairingTest, OptimalWithUniformSteps) {
  const Curve in = NoisyTrack(80, false, 1);
  for (double kappa : {1.0, 1e3}) {
    const double alpha = kappa * std::pow(0.01, 4);
    ExpectOptimal(in, Smooth(in, Alpha(alpha)), alpha);
  }
}

TEST(PositionFairingTest, OptimalWithJitteredStepsAndWeights) {
  Curve in = NoisyTrack(80, true, 2);
  in.weight.assign(in.frames(), 1.0);
  for (int k = 0; k < 80; k += 7) in.weight[k] = 0.25;
  in.weight[30] = 0;
  const double alpha = 100 * std::pow(0.01, 4);
  ExpectOptimal(in, Smooth(in, Alpha(alpha)), alpha);
}

TEST(PositionFairingTest, AgreesWithGradientDescent) {
  const Curve in = NoisyTrack(40, true, 3);
  const double alpha = 5 * std::pow(0.01, 4);
  SmoothingOptions gd = Alpha(alpha);
  gd.method = Method::kGradientDescent;
  // A line search on function values cannot resolve a relative gradient much below 1e-8 in
  // double precision; 1e-7 already pins the objective to ~1e-12 relative.
  gd.tolerance = 1e-7;
  gd.max_iterations = 200000;
  TrackSummary exact_summary, gd_summary;
  Smooth(in, Alpha(alpha), &exact_summary);
  Smooth(in, gd, &gd_summary);
  EXPECT_TRUE(gd_summary.position.converged)
      << gd_summary.position.iterations << " iterations, gradient " << gd_summary.position.gradient_norm;
  EXPECT_NEAR(gd_summary.position.objective, exact_summary.position.objective,
              1e-8 * exact_summary.position.objective);
}

TEST(PositionFairingTest, CommutesWithScalingAndTranslation) {
  const Curve in = NoisyTrack(120, true, 4);
  const double alpha = 50 * std::pow(0.01, 4);
  const Curve out = Smooth(in, Alpha(alpha));
  Curve moved = in;
  const double s = 3.7, t[3] = {1.0, -2.0, 5.0};
  for (size_t i = 0; i < moved.position.size(); ++i) moved.position[i] = s * in.position[i] + t[i % 3];
  const Curve moved_out = Smooth(moved, Alpha(alpha));
  for (size_t i = 0; i < out.position.size(); ++i) {
    EXPECT_NEAR(moved_out.position[i], s * out.position[i] + t[i % 3], 1e-11);
  }
}

TEST(PositionFairingTest, TimeReversalReversesTheOutput) {
  const Curve in = NoisyTrack(100, true, 5);
  const double alpha = 20 * std::pow(0.01, 4);
  const Curve out = Smooth(in, Alpha(alpha));
  Curve rev;
  const size_t n = in.frames();
  for (size_t k = 0; k < n; ++k) {
    const size_t r = n - 1 - k;
    rev.time.push_back(in.time.back() - in.time[r]);
    rev.position.insert(rev.position.end(), &in.position[3 * r], &in.position[3 * r + 3]);
  }
  const Curve rev_out = Smooth(rev, Alpha(alpha));
  for (size_t k = 0; k < n; ++k) {
    for (int d = 0; d < 3; ++d) {
      EXPECT_NEAR(rev_out.position[3 * (n - 1 - k) + d], out.position[3 * k + d], 1e-12);
    }
  }
}

TEST(PositionFairingTest, ZeroAlphaReturnsTheInput) {
  const Curve in = NoisyTrack(50, true, 6);
  const Curve out = Smooth(in, Alpha(0));
  EXPECT_EQ(out.position, in.position);
}

// The distance from the least-squares line falls like 1/alpha as alpha grows.
TEST(PositionFairingTest, HugeAlphaGivesTheLeastSquaresLine) {
  const Curve in = NoisyTrack(50, true, 7);
  const size_t n = in.frames();
  double st = 0, stt = 0;
  for (double t : in.time) {
    st += t;
    stt += t * t;
  }
  auto deviation = [&](double kappa) {
    const Curve out = Smooth(in, Alpha(kappa * std::pow(0.01, 4)));
    double worst = 0;
    for (int d = 0; d < 3; ++d) {
      double sx = 0, stx = 0;
      for (size_t k = 0; k < n; ++k) {
        sx += in.position[3 * k + d];
        stx += in.time[k] * in.position[3 * k + d];
      }
      const double b = (n * stx - st * sx) / (n * stt - st * st);
      const double a = (sx - b * st) / n;
      for (size_t k = 0; k < n; ++k) {
        worst = std::max(worst, std::abs(out.position[3 * k + d] - (a + b * in.time[k])));
      }
    }
    return worst;
  };
  // (Beyond alpha/h^4 ~ 1e8 rounding, ~16 eps alpha/h^4 relative, outweighs the 1/alpha term.)
  const double d5 = deviation(1e5), d6 = deviation(1e6), d7 = deviation(1e7), d8 = deviation(1e8);
  EXPECT_LT(d6, d5 / 5);
  EXPECT_LT(d7, d6 / 5);
  EXPECT_LT(d8, d7 / 5);
  EXPECT_LT(d8, 1e-6);
}

TEST(PositionFairingTest, DividedDifferencesReduceToThePaperForConstantSteps) {
  // Eq. (15): (x_{i+1} - 2 x_i + x_{i-1}) / h^2 with constant h.
  std::vector<double> t;
  for (int k = 0; k < 10; ++k) t.push_back(0.5 + k * 0.0125);
  const Timeline tl(t);
  for (int i = 1; i < 9; ++i) {
    const SecondDifference s = tl.Difference(i);
    const double h2 = tl.Step(i) * tl.Step(i - 1);
    EXPECT_NEAR(s.a * h2, 1, 1e-9);
    EXPECT_NEAR(s.b * h2, -2, 1e-9);
    EXPECT_NEAR(s.c * h2, 1, 1e-9);
  }
  // And the objective equals the paper's constant-h formula on a uniform track.
  const Curve in = NoisyTrack(30, false, 8);
  const double alpha = 3 * std::pow(0.01, 4), h = 0.01;
  double paper = 0;
  for (size_t k = 0; k < in.frames(); ++k) {
    for (int d = 0; d < 3; ++d) {
      if (k >= 1 && k + 1 < in.frames()) {
        const double dd = (in.position[3 * (k + 1) + d] - 2 * in.position[3 * k + d] +
                           in.position[3 * (k - 1) + d]) /
                          (h * h);
        paper += alpha * dd * dd;
      }
    }
  }
  EXPECT_NEAR(ReferencePositionObjective(in, in.position, alpha), paper, 1e-9 * paper);
}

TEST(PositionFairingTest, FillsMissingFramesWhateverTheirValues) {
  Curve clean = SyntheticCurve(300, 0.01, true, false);
  Curve in = clean;
  AddNoise(in, 9, 0.001, 0);
  in.weight.assign(in.frames(), 1.0);
  for (int k = 100; k < 140; ++k) in.weight[k] = 0;
  Curve with_nan = in, with_junk = in;
  for (int k = 100; k < 140; ++k) {
    for (int d = 0; d < 3; ++d) {
      with_nan.position[3 * k + d] = std::nan("");
      with_junk.position[3 * k + d] = 1e6 * (d + 1);
    }
  }
  const double alpha = 100 * std::pow(0.01, 4);
  const Curve a = Smooth(with_nan, Alpha(alpha)), b = Smooth(with_junk, Alpha(alpha));
  for (size_t i = 0; i < a.position.size(); ++i) {
    ASSERT_TRUE(std::isfinite(a.position[i]));
    EXPECT_EQ(a.position[i], b.position[i]);
  }
  // The fill follows the true motion closely (a smooth 0.4 s gap) and is smooth itself.
  for (int k = 100; k < 140; ++k) {
    for (int d = 0; d < 3; ++d) {
      EXPECT_NEAR(a.position[3 * k + d], clean.position[3 * k + d], 0.01) << k;
    }
  }
  // alpha = 0 fills the gap by the minimum-energy curve between the observed frames.
  const Curve z = Smooth(with_nan, Alpha(0));
  for (int k = 0; k < 300; ++k) {
    for (int d = 0; d < 3; ++d) {
      ASSERT_TRUE(std::isfinite(z.position[3 * k + d]));
      if (k < 100 || k >= 140) {
        EXPECT_EQ(z.position[3 * k + d], in.position[3 * k + d]);
      }
    }
  }
}

// Open ends: a track that starts and ends with runs of missing frames (0.6 s and 2 s of a
// jittered 100 Hz track). The optimum there is the line through the observed end's two
// instants, the observed span is the optimum of its frames alone, and reversing time reverses
// the output (up to kappa = 1e5: stiffer, the span's own rounding is larger than the bounds).
TEST(PositionFairingTest, OpenEndsLieOnTheLineThroughTheObservedEnd) {
  Curve in = NoisyTrack(600, true, 12);
  in.weight.assign(in.frames(), 1.0);
  const size_t first = 60, last = 399, n = in.frames();
  for (size_t k = 0; k < n; ++k) {
    if (k < first || k > last) in.weight[k] = 0;
  }
  Curve observed = Frames(in, first, last + 1);
  Curve rev = in;
  for (size_t k = 0; k < n; ++k) {
    const size_t r = n - 1 - k;
    rev.time[k] = in.time.back() - in.time[r];
    rev.weight[k] = in.weight[r];
    std::copy_n(&in.position[3 * r], 3, &rev.position[3 * k]);
  }
  for (double kappa : {1.0, 1e3, 1e5}) {
    const double alpha = kappa * std::pow(0.01, 4);
    const Curve out = Smooth(in, Alpha(alpha)), rev_out = Smooth(rev, Alpha(alpha));
    const Curve span = Smooth(observed, Alpha(alpha));
    for (size_t k = 0; k < n; ++k) {
      for (int d = 0; d < 3; ++d) {
        const double v = out.position[3 * k + d];
        // The span's rounding (the band's condition grows as kappa), carried along the line.
        // Solved through the missing runs, the ends drifted by 2e-11 m a step at kappa = 1.
        const double out_by = k < first ? first - k : k > last ? k - last : 0;
        ASSERT_NEAR(rev_out.position[3 * (n - 1 - k) + d], v, 1e-14 * kappa * (1 + out_by))
            << kappa << ": frame " << k;
        if (k >= first && k <= last) {
          ASSERT_NEAR(span.position[3 * (k - first) + d], v, 1e-12) << kappa << ": frame " << k;
        }
      }
      if (k == 0 || k + 1 == n || (k > first && k < last)) continue;
      const SecondDifference s =
          DividedDifference(in.time[k] - in.time[k - 1], in.time[k + 1] - in.time[k]);
      for (int d = 0; d < 3; ++d) {
        const double dd = s.a * out.position[3 * (k - 1) + d] + s.b * out.position[3 * k + d] +
                          s.c * out.position[3 * (k + 1) + d];
        ASSERT_LE(std::abs(dd), 1e-9) << kappa << ": frame " << k << " (m/s^2)";
      }
    }
  }
}

TEST(PositionFairingTest, RepeatedTimesAreOneInstant) {
  // Frames 5, 6, 7 share one time: the energy sees one instant whose data is their mean.
  Curve in = NoisyTrack(40, true, 10);
  Curve dup = in;
  dup.time.insert(dup.time.begin() + 6, 2, in.time[5]);
  const double extra1[3] = {in.position[15] + 0.01, in.position[16], in.position[17] - 0.02};
  const double extra2[3] = {in.position[15] - 0.004, in.position[16] + 0.003, in.position[17]};
  dup.position.insert(dup.position.begin() + 18, extra2, extra2 + 3);
  dup.position.insert(dup.position.begin() + 18, extra1, extra1 + 3);
  const double alpha = 10 * std::pow(0.01, 4);
  const Curve out = Smooth(dup, Alpha(alpha));
  for (int k = 6; k <= 7; ++k) {
    for (int d = 0; d < 3; ++d) EXPECT_EQ(out.position[3 * k + d], out.position[15 + d]);
  }
  // Equivalent single-frame problem: mean of the three with weight 3.
  Curve merged = in;
  merged.weight.assign(in.frames(), 1.0);
  merged.weight[5] = 3;
  for (int d = 0; d < 3; ++d) {
    merged.position[15 + d] = (in.position[15 + d] + extra1[d] + extra2[d]) / 3;
  }
  const Curve m = Smooth(merged, Alpha(alpha));
  for (size_t k = 0; k < in.frames(); ++k) {
    const size_t kd = k <= 5 ? k : k + 2;
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(out.position[3 * kd + d], m.position[3 * k + d], 1e-12);
  }
}

TEST(PositionFairingTest, MillionFramesStayFinite) {
  const int n = 1000000;
  Curve in = SyntheticCurve(n, 0.001, true, false);
  AddNoise(in, 12, 0.002, 0);
  SmoothingOptions o = Alpha(1e3 * std::pow(0.001, 4));
  TrackSummary s;
  const Curve out = Smooth(in, o, &s);
  for (double v : out.position) ASSERT_TRUE(std::isfinite(v));
  EXPECT_LT(s.position.energy_after, s.position.energy_before);
  EXPECT_LT(PositionRmse(out, SyntheticCurve(n, 0.001, true, false)), 0.002);
}

}  // namespace
}  // namespace posefair::testing
