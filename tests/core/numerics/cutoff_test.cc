// The cutoff convention of method.md: gain 1/2 at the cutoff, checked on the formula and on
// sinusoids through the real solvers, for positions and orientations.
#include "core/numerics/cutoff.h"
#include "core/batch/internal/smoothing_weight.h"

#include <cmath>

#include "core/batch/smoother.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(CutoffTest, WeightAndCutoffAreInverse) {
  for (double h : {0.001, 0.01, 1.0 / 30}) {
    for (double f : {0.1, 1.0, 6.0, 0.45 / h}) {
      const double w = WeightFromCutoff(f, h);
      EXPECT_NEAR(SmootherGain(w, h, f), 0.5, 1e-12);
      EXPECT_NEAR(CutoffFromWeight(w, h), f, 1e-9 * f);
    }
  }
  EXPECT_EQ(CutoffFromWeight(0, 0.01), 50);
}

TEST(CutoffTest, SmallCutoffMatchesTheContinuousLimit) {
  // alpha ~ 1 / (2 pi f)^4 when f h is small.
  const double f = 2, h = 1e-4;
  EXPECT_NEAR(WeightFromCutoff(f, h) * std::pow(2 * kPi * f, 4), 1, 1e-5);
}

TEST(CutoffTest, DefaultCutoffIsSixHertzOrAQuarterOfTheRate) {
  absl::StatusOr<double> w = ResolveSmoothingWeight({}, {}, 0.01, "x");
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(CutoffFromWeight(*w, 0.01), kDefaultCutoffHz, 1e-9);
  w = ResolveSmoothingWeight({}, {}, 0.1, "x");  // 10 Hz tracker
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(CutoffFromWeight(*w, 0.1), 2.5, 1e-9);
}

// Amplitude of the response at frequency f over the middle half of the track, by projection.
double InteriorAmplitude(const std::vector<double>& t, const std::vector<double>& v, double f) {
  double s = 0, c = 0;
  const size_t a = t.size() / 4, b = 3 * t.size() / 4;
  for (size_t k = a; k < b; ++k) {
    s += v[k] * std::sin(2 * kPi * f * t[k]);
    c += v[k] * std::cos(2 * kPi * f * t[k]);
  }
  return 2 * std::sqrt(s * s + c * c) / (b - a);
}

TEST(CutoffTest, PositionSinusoidAtTheCutoffComesOutAtHalfGain) {
  const double h = 0.01, f = 5;
  Curve c;
  for (int k = 0; k < 2000; ++k) {
    c.time.push_back(k * h);
    const double v = 0.1 * std::sin(2 * kPi * f * k * h);
    c.position.insert(c.position.end(), {v, 0, 0});
  }
  SmoothingOptions o;
  o.position_cutoff_hz = f;
  const Curve out = Smooth(c, o);
  std::vector<double> x;
  for (size_t k = 0; k < c.frames(); ++k) x.push_back(out.position[3 * k]);
  EXPECT_NEAR(InteriorAmplitude(c.time, x, f) / 0.1, 0.5, 0.02);
}

TEST(CutoffTest, OrientationSinusoidAtTheCutoffComesOutAtHalfGain) {
  const double h = 0.01, f = 4, amplitude = 0.05;  // small angles: the filter is linear there
  Curve c;
  for (int k = 0; k < 2000; ++k) {
    c.time.push_back(k * h);
    const Quat q = Exp(Vec3(0, amplitude * std::sin(2 * kPi * f * k * h), 0));
    c.orientation.insert(c.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
  }
  SmoothingOptions o;
  o.orientation_cutoff_hz = f;
  const Curve out = Smooth(c, o);
  std::vector<double> angle;
  for (size_t k = 0; k < c.frames(); ++k) angle.push_back(Log(out.q(k)).y());
  EXPECT_NEAR(InteriorAmplitude(c.time, angle, f) / amplitude, 0.5, 0.02);
}

}  // namespace
}  // namespace posefair::testing
