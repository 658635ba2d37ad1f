// Eq. (23) by Riemannian Gauss-Newton: optimality against an independent objective with
// finite differences over right perturbations, agreement with the paper's gradient descent,
// invariances, limits, numerics at 1e-9 rad and near pi, gaps, repeated times and signs.
#include "core/batch/internal/orientation_fairing.h"

#include <cmath>
#include <random>

#include "core/batch/smoother.h"
#include "gtest/gtest.h"
#include "tests/support/reference_objective.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

SmoothingOptions Beta(double beta) {
  SmoothingOptions o;
  o.beta = beta;
  return o;
}

Curve NoisyRotations(int n, bool jitter, unsigned seed, double sigma = 0.01) {
  Curve c = SyntheticCurve(n, 0.01, false, true);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.004, 0.004);
  if (jitter) {
    for (int k = 1; k < n; ++k) c.time[k] = c.time[k - 1] + 0.01 + u(rng);
  }
  AddNoise(c, seed, 0, sigma);
  return c;
}

double MaxAngle(const Curve& a, const Curve& b) {
  double worst = 0;
  for (size_t k = 0; k < a.frames(); ++k) worst = std::max(worst, AngleBetween(a.q(k), b.q(k)));
  return worst;
}

void ExpectOptimal(const Curve& in, const Curve& out, double beta) {
  const std::vector<double> g_out = FiniteDifferenceOrientationGradient(in, out.orientation, beta);
  const std::vector<double> g_in = FiniteDifferenceOrientationGradient(in, in.orientation, beta);
  EXPECT_LE(NormOf(g_out), 1e-7 * NormOf(g_in));
  const double g = ReferenceOrientationObjective(in, out.orientation, beta);
  std::mt19937 rng(13);
  std::normal_distribution<double> n(0, 1e-5);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x = out.orientation;
    for (size_t k = 0; k < in.frames(); ++k) {
      StoreQuat(LoadQuat(&x[4 * k]) * Exp(Vec3(n(rng), n(rng), n(rng))), &x[4 * k]);
    }
    EXPECT_GE(ReferenceOrientationObjective(in, x, beta), g * (1 - 1e-13)) << trial;
  }
}

TEST(OrientationFairingTest, OptimalWithUniformSteps) {
  const Curve in = NoisyRotations(60, false, 1);
  for (double kappa : {1.0, 1e3, 1e5, 1e7}) {
    const double beta = kappa * std::pow(0.01, 4);
    TrackSummary s;
    const Curve out = Smooth(in, Beta(beta), &s);
    EXPECT_TRUE(s.orientation.converged);
    ExpectOptimal(in, out, beta);
  }
}

TEST(OrientationFairingTest, OptimalWithJitteredStepsWeightsAndFastRotation) {
  // Large angular steps (up to ~0.5 rad per frame) exercise the trig branches of log and Jr^-1.
  Curve in = SyntheticCurve(50, 0.01, false, true);
  for (size_t k = 0; k < in.frames(); ++k) {
    StoreQuat(in.q(k) * Exp(Vec3(0, 0, 0.4 * k)), &in.orientation[4 * k]);
  }
  AddNoise(in, 2, 0, 0.02);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.004, 0.004);
  for (size_t k = 1; k < in.frames(); ++k) in.time[k] = in.time[k - 1] + 0.01 + u(rng);
  in.weight.assign(in.frames(), 1.0);
  in.weight[7] = 0.3;
  in.weight[20] = 0;
  const double beta = 50 * std::pow(0.01, 4);
  ExpectOptimal(in, Smooth(in, Beta(beta)), beta);
}

TEST(OrientationFairingTest, AgreesWithGradientDescent) {
  const Curve in = NoisyRotations(30, true, 3);
  const double beta = 5 * std::pow(0.01, 4);
  SmoothingOptions gd = Beta(beta);
  gd.method = Method::kGradientDescent;
  gd.tolerance = 1e-7;
  gd.max_iterations = 200000;
  TrackSummary exact, descent;
  Smooth(in, Beta(beta), &exact);
  Smooth(in, gd, &descent);
  EXPECT_TRUE(descent.orientation.converged) << descent.orientation.iterations;
  EXPECT_NEAR(descent.orientation.objective, exact.orientation.objective,
              1e-8 * exact.orientation.objective);
}

TEST(OrientationFairingTest, CommutesWithAFixedRotation) {
  const Curve in = NoisyRotations(100, true, 4);
  const double beta = 100 * std::pow(0.01, 4);
  const Curve out = Smooth(in, Beta(beta));
  std::mt19937 rng(4);
  const Quat r = RandomRotation(rng);
  Curve rotated = in;
  for (size_t k = 0; k < in.frames(); ++k) StoreQuat(r * in.q(k), &rotated.orientation[4 * k]);
  const Curve rotated_out = Smooth(rotated, Beta(beta));
  for (size_t k = 0; k < in.frames(); ++k) {
    EXPECT_LT(AngleBetween(rotated_out.q(k), r * out.q(k)), 1e-10) << k;
  }
}

TEST(OrientationFairingTest, IgnoresInputSigns) {
  const Curve in = NoisyRotations(100, true, 5);
  const double beta = 100 * std::pow(0.01, 4);
  const Curve out = Smooth(in, Beta(beta));
  Curve flipped = in;
  std::mt19937 rng(5);
  for (size_t k = 0; k < in.frames(); ++k) {
    if (rng() % 2) {
      for (int d = 0; d < 4; ++d) flipped.orientation[4 * k + d] *= -1;
    }
  }
  TrackSummary s;
  const Curve flipped_out = Smooth(flipped, Beta(beta), &s);
  EXPECT_GT(s.input_sign_flips, 10);
  // Same rotations, and with continuous signs even the same quaternions.
  for (size_t i = 0; i < out.orientation.size(); ++i) {
    EXPECT_NEAR(flipped_out.orientation[i], out.orientation[i], 1e-12);
  }
}

TEST(OrientationFairingTest, TimeReversalReversesTheOutput) {
  const Curve in = NoisyRotations(80, true, 6);
  const double beta = 30 * std::pow(0.01, 4);
  const Curve out = Smooth(in, Beta(beta));
  Curve rev;
  const size_t n = in.frames();
  for (size_t k = 0; k < n; ++k) {
    const size_t r = n - 1 - k;
    rev.time.push_back(in.time.back() - in.time[r]);
    rev.orientation.insert(rev.orientation.end(), &in.orientation[4 * r],
                           &in.orientation[4 * r + 4]);
  }
  const Curve rev_out = Smooth(rev, Beta(beta));
  for (size_t k = 0; k < n; ++k) {
    EXPECT_LT(AngleBetween(rev_out.q(n - 1 - k), out.q(k)), 1e-10);
  }
}

TEST(OrientationFairingTest, ZeroBetaReturnsTheInput) {
  const Curve in = NoisyRotations(40, true, 7);
  const Curve out = Smooth(in, Beta(0));
  EXPECT_LT(MaxAngle(in, out), 1e-15);  // the input, renormalised
}

TEST(OrientationFairingTest, HugeBetaGivesConstantAngularVelocity) {
  const Curve in = NoisyRotations(60, false, 8, 0.05);
  auto spread = [&](double kappa) {
    const Curve out = Smooth(in, Beta(kappa * std::pow(0.01, 4)));
    // On a geodesic the body-frame steps log(q_i^-1 q_{i+1}) are all equal.
    const Vec3 u0 = Log(out.q(0).conjugate() * out.q(1));
    double worst = 0;
    for (size_t i = 1; i + 1 < in.frames(); ++i) {
      worst = std::max(worst, (Log(out.q(i).conjugate() * out.q(i + 1)) - u0).norm());
    }
    return worst;
  };
  const double s4 = spread(1e4), s6 = spread(1e6), s8 = spread(1e8);
  // The spread falls like 1/beta (about 100x per 100x here).
  EXPECT_LT(s6, s4 / 10);
  EXPECT_LT(s8, s6 / 30);
  EXPECT_LT(s8, 2e-6);
}

TEST(OrientationFairingTest, TinyRotationsStayFinite) {
  // A whole track within 1e-9 rad of the identity: log/exp series, no 0/0.
  Curve in;
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0, 1e-9);
  for (int k = 0; k < 200; ++k) {
    in.time.push_back(0.01 * k);
    const Quat q = Exp(Vec3(1e-9 * std::sin(0.1 * k) + g(rng), g(rng), g(rng)));
    in.orientation.insert(in.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
  }
  TrackSummary s;
  const Curve out = Smooth(in, Beta(100 * std::pow(0.01, 4)), &s);
  for (double v : out.orientation) ASSERT_TRUE(std::isfinite(v));
  EXPECT_TRUE(s.orientation.converged);
  EXPECT_LT(s.orientation.energy_after, s.orientation.energy_before);
  EXPECT_LT(s.orientation.max_correction, 1e-8);
}

TEST(OrientationFairingTest, RotationsNearPiStayFinite) {
  // Orientations at pi - 1e-6 rad from the identity (w ~ 5e-7), with random signs, noise and
  // a slow drift: the w >= 0 convention must not turn them into jumps.
  Curve in;
  std::mt19937 rng(10);
  std::normal_distribution<double> g(0, 1e-3);
  const Vec3 axis = Vec3(1, 2, -0.5).normalized();
  for (int k = 0; k < 200; ++k) {
    in.time.push_back(0.01 * k);
    Quat q = Exp((kPi - 1e-6) * axis) * Exp(Vec3(0.002 * k, 0, 0) + Vec3(g(rng), g(rng), g(rng)));
    if (k % 3 == 0) q = Quat(-q.w(), -q.x(), -q.y(), -q.z());
    in.orientation.insert(in.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
  }
  TrackSummary s;
  const Curve out = Smooth(in, Beta(100 * std::pow(0.01, 4)), &s);
  for (double v : out.orientation) ASSERT_TRUE(std::isfinite(v));
  EXPECT_TRUE(s.orientation.converged);
  EXPECT_LT(s.orientation.max_correction, 0.01);
  EXPECT_LT(s.orientation.energy_after, s.orientation.energy_before);
}

TEST(OrientationFairingTest, FillsMissingFramesWhateverTheirValues) {
  const Curve clean = SyntheticCurve(300, 0.01, false, true);
  Curve in = clean;
  AddNoise(in, 11, 0, 0.005);
  in.weight.assign(in.frames(), 1.0);
  for (int k = 100; k < 140; ++k) in.weight[k] = 0;
  Curve with_nan = in, with_junk = in;
  for (int k = 100; k < 140; ++k) {
    for (int d = 0; d < 4; ++d) {
      with_nan.orientation[4 * k + d] = std::nan("");
      with_junk.orientation[4 * k + d] = d == 0 ? 0 : 5;  // not even unit
    }
  }
  const double beta = 100 * std::pow(0.01, 4);
  const Curve a = Smooth(with_nan, Beta(beta)), b = Smooth(with_junk, Beta(beta));
  for (size_t i = 0; i < a.orientation.size(); ++i) {
    ASSERT_TRUE(std::isfinite(a.orientation[i]));
    EXPECT_EQ(a.orientation[i], b.orientation[i]);
  }
  for (int k = 100; k < 140; ++k) EXPECT_LT(AngleBetween(a.q(k), clean.q(k)), 0.02) << k;
  // beta = 0: observed frames kept, the gap filled by the minimum-energy curve.
  TrackSummary s;
  const Curve z = Smooth(with_nan, Beta(0), &s);
  for (int k = 0; k < 300; ++k) {
    ASSERT_TRUE(std::isfinite(z.orientation[4 * k]));
    if (k < 100 || k >= 140) {
      EXPECT_LT(AngleBetween(z.q(k), in.q(k)), 1e-15);
    }
  }
  EXPECT_TRUE(s.orientation.converged);
}

TEST(OrientationFairingTest, RepeatedTimesShareOneOutput) {
  Curve in = NoisyRotations(40, true, 12);
  Curve dup = in;
  dup.time.insert(dup.time.begin() + 11, in.time[10]);
  const Quat extra = in.q(10) * Exp(Vec3(0.02, -0.01, 0.0));
  dup.orientation.insert(dup.orientation.begin() + 44, {extra.w(), extra.x(), extra.y(), extra.z()});
  const double beta = 20 * std::pow(0.01, 4);
  TrackSummary s;
  const Curve out = Smooth(dup, Beta(beta), &s);
  EXPECT_EQ(s.instants, 40);
  EXPECT_EQ(s.frames, 41);
  for (int d = 0; d < 4; ++d) EXPECT_EQ(out.orientation[40 + d], out.orientation[44 + d]);
  EXPECT_TRUE(s.orientation.converged);
}

TEST(OrientationFairingTest, OutputSigns) {
  Curve in = NoisyRotations(50, false, 13);
  for (size_t k = 0; k < in.frames(); k += 2) {
    for (int d = 0; d < 4; ++d) in.orientation[4 * k + d] *= -1;
  }
  SmoothingOptions o = Beta(10 * std::pow(0.01, 4));
  const Curve continuous = Smooth(in, o);
  EXPECT_GE(continuous.orientation[0], 0);
  for (size_t k = 1; k < in.frames(); ++k) {
    EXPECT_GE(continuous.q(k).dot(continuous.q(k - 1)), 0) << k;
  }
  o.output_sign = OutputSign::kMatchInput;
  const Curve matched = Smooth(in, o);
  for (size_t k = 0; k < in.frames(); ++k) {
    EXPECT_GE(matched.q(k).dot(in.q(k)), 0) << k;
    EXPECT_LT(AngleBetween(matched.q(k), continuous.q(k)), 1e-15);
  }
}

// Also a regression test: at a million frames G's rounding noise (~1e-11 of ~140) exceeds the
// last steps' true decrease, and an objective-only acceptance test stalled at 100 iterations.
TEST(OrientationFairingTest, MillionFramesStayFiniteAndConverge) {
  const int n = 1000000;
  Curve in = SyntheticCurve(n, 0.001, false, true);
  AddNoise(in, 14, 0, 0.5 * 3.14159265358979 / 180);
  const Curve clean = SyntheticCurve(n, 0.001, false, true);
  for (double kappa : {1.0, 1e3}) {
    TrackSummary s;
    const Curve out = Smooth(in, Beta(kappa * std::pow(0.001, 4)), &s);
    for (double v : out.orientation) ASSERT_TRUE(std::isfinite(v));
    EXPECT_TRUE(s.orientation.converged) << kappa;
    EXPECT_LE(s.orientation.iterations, 5) << kappa;
    EXPECT_LT(AngleRms(out, clean), AngleRms(in, clean)) << kappa;
  }
}

// A strong weight on fast turns (2 Hz at 1 kHz, 2 rad/s about one axis): the gradient rule,
// measured against the data's gradient (the noise's roughness times beta), held after two
// iterations with a smooth error of ~1e-5 rad left. The step the factor gives decides instead:
// the result is the solve run to the gradient's rounding floor, to 1e-7 rad (the step bound).
TEST(OrientationFairingTest, AStrongWeightOnFastTurnsSolvesToTheOptimum) {
  constexpr double kStep = 0.001;
  Curve in = SyntheticCurve(8000, kStep, false, true);
  for (size_t k = 0; k < in.frames(); ++k) {
    StoreQuat(in.q(k) * Exp(Vec3(0, 0, 2 * in.time[k])), &in.orientation[4 * k]);
  }
  AddNoise(in, 16, 0, 0.5 * kPi / 180);
  SmoothingOptions o;
  o.orientation_cutoff_hz = 2;
  TrackSummary s;
  const Curve out = Smooth(in, o, &s);
  EXPECT_TRUE(s.orientation.converged) << s.orientation.termination_message;
  o.tolerance = 1e-16;
  o.max_iterations = 30;
  TrackSummary floor;
  const Curve reference = Smooth(in, o, &floor);
  EXPECT_NE(floor.orientation.termination_message.find("rounding floor"), std::string::npos)
      << floor.orientation.termination_message;
  EXPECT_LE(MaxAngle(out, reference), 1e-7) << s.orientation.termination_message;
}

// A very stiff weight on a long turn (3 s of 1 rad/s about one axis at 100 Hz, 0.03 Hz: the
// stiff end of GCV's search, beta/h^4 ~ 1e11, where the default mode lands on such a turn):
// the chordal start's uneven speed leaves beta |e| far above the data term, the default rows
// are indefinite there, and Marquardt-damped steps had crawled through max_iterations with
// 0.06 rad RMS left (0.16 worst, against 0.005 of noise). 2 J^T J rows give the steps instead.
TEST(OrientationFairingTest, AVeryStiffWeightOnALongTurnSolvesToTheOptimum) {
  Curve truth;
  const Curve in = SteadyTurn(300, 0.01, 0, 1, 0.005, 1, &truth);
  SmoothingOptions o;
  o.orientation_cutoff_hz = 0.0283;
  TrackSummary s;
  const Curve out = Smooth(in, o, &s);
  EXPECT_TRUE(s.orientation.converged) << s.orientation.termination_message;
  EXPECT_LE(s.orientation.iterations, 4) << s.orientation.termination_message;
  ExpectOptimal(in, out, s.orientation.smoothing_weight);
  EXPECT_LT(MaxAngle(out, truth), 1e-3);
}

TEST(OrientationFairingTest, MaxIterationsIsHonouredAndReported) {
  const Curve in = NoisyRotations(100, true, 15, 0.05);
  SmoothingOptions o = Beta(1e3 * std::pow(0.01, 4));
  o.max_iterations = 1;
  TrackSummary s;
  Smooth(in, o, &s);
  EXPECT_EQ(s.orientation.iterations, 1);
  EXPECT_FALSE(s.orientation.converged);
}

}  // namespace
}  // namespace posefair::testing
