// The 1-euro filter: its closed form at speed coefficient 0, rest and geodesic invariants on
// the sphere, sign-flip invariance, zero lag, the edges of live input, and real data.
#include "core/live/one_euro_filter.h"

#include <cmath>
#include <memory>
#include <vector>

#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

std::unique_ptr<OneEuroFilter> Make(const OneEuroOptions& o, bool p = true, bool q = true) {
  absl::StatusOr<std::unique_ptr<OneEuroFilter>> f = OneEuroFilter::Create(StreamLayout{p, q}, o);
  EXPECT_TRUE(f.ok()) << f.status();
  return f.ok() ? std::move(*f) : nullptr;
}

// Speed coefficient 0 makes it a first-order low-pass of fixed cutoff: a step of height 1
// reaches 1 - (1 - a)^k after k steps.
TEST(OneEuroFilterTest, WithoutSpeedTermItIsTheExponentialLowPass) {
  OneEuroOptions o;
  o.min_cutoff_hz = 2;
  o.speed_coefficient = 0;
  auto f = Make(o, true, false);
  const double dt = 0.01, a = OneEuroFilter::SmoothingFactor(2, dt);
  EXPECT_NEAR(a, 1 / (1 + 1 / (2 * M_PI * 2 * dt)), 1e-15);
  std::vector<StreamFrame> out;
  StreamFrame s;
  s.time = 0;
  ASSERT_TRUE(f->Push(s, out).ok());
  s.position = {1, 0, 0};
  for (int k = 1; k <= 50; ++k) {
    s.time = k * dt;
    ASSERT_TRUE(f->Push(s, out).ok());
    ASSERT_EQ(out.size(), static_cast<size_t>(k + 1));  // zero lag: out as it arrives
    EXPECT_NEAR(out.back().position[0], 1 - std::pow(1 - a, k), 1e-12);
  }
}

TEST(OneEuroFilterTest, RestStaysAtRestAndRotationStaysOnItsGeodesic) {
  auto f = Make(OneEuroOptions());
  std::vector<StreamFrame> out;
  const Vec3 axis = Vec3(1, 2, -0.5).normalized();
  for (int k = 0; k < 200; ++k) {
    StreamFrame s;
    s.time = k * 0.01;
    s.position = {0.1, 0.2, 0.3};
    StoreQuat(Exp(axis * 2.0 * s.time), s.orientation.data());  // 2 rad/s about one axis
    ASSERT_TRUE(f->Push(s, out).ok());
    EXPECT_EQ(out.back().position, s.position);
    const Vec3 v = Log(LoadQuat(out.back().orientation.data()));
    EXPECT_LT((v - axis * v.dot(axis)).norm(), 1e-12) << "off the geodesic at frame " << k;
    EXPECT_LE(v.norm(), 2.0 * s.time + 1e-12);  // it lags behind, never ahead
  }
}

TEST(OneEuroFilterTest, SpeedTermCutsLagOnFastMotion) {
  auto lag_at_end = [](double speed_coefficient) {
    OneEuroOptions o;
    o.speed_coefficient = speed_coefficient;
    o.orientation_speed_coefficient = speed_coefficient;
    auto f = Make(o);
    std::vector<StreamFrame> out;
    StreamFrame s;
    for (int k = 0; k < 300; ++k) {
      s.time = k * 0.01;
      s.position = {s.time, 0, 0};  // 1 m/s
      StoreQuat(Exp(Vec3(0, 0, 1) * s.time), s.orientation.data());  // 1 rad/s
      EXPECT_TRUE(f->Push(s, out).ok());
    }
    return std::pair(s.time - out.back().position[0],
                     AngleBetween(LoadQuat(s.orientation.data()),
                                  LoadQuat(out.back().orientation.data())));
  };
  const auto slow = lag_at_end(0), fast = lag_at_end(20);
  EXPECT_LT(fast.first, slow.first / 3);
  EXPECT_LT(fast.second, slow.second / 3);
}

TEST(OneEuroFilterTest, SignFlipsMissingAndRepeatedFrames) {
  Curve c = SyntheticCurve(200, 0.01);
  AddNoise(c, 5, 0.002, 0.01);
  c.weight.assign(c.frames(), 1);
  c.weight[0] = c.weight[1] = 0;  // leading missing frames wait for the first observed one
  for (size_t k = 50; k < 60; ++k) c.weight[k] = 0;
  c.time[101] = c.time[100];
  Curve flipped = c;
  for (size_t k = 0; k < c.frames(); k += 2) {
    for (int d = 0; d < 4; ++d) flipped.orientation[4 * k + d] *= -1;
  }
  auto f = Make(OneEuroOptions()), g = Make(OneEuroOptions());
  const Curve out = RunStream(*f, c), out_flipped = RunStream(*g, flipped);
  for (size_t k = 0; k < c.frames(); ++k) {
    EXPECT_LT(AngleBetween(out.q(k), out_flipped.q(k)), 1e-12) << "frame " << k;
    if (k > 0) {
      EXPECT_GE(out.q(k).dot(out.q(k - 1)), 0);
    }
  }
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(out.position[d], c.position[6 + d]);  // frames 0, 1 take frame 2's value
    EXPECT_EQ(out.position[3 * 55 + d], out.position[3 * 49 + d]);  // the gap holds
    EXPECT_EQ(out.position[3 * 101 + d], out.position[3 * 100 + d]);
  }
}

TEST(OneEuroFilterTest, RefusesBadOptions) {
  OneEuroOptions o;
  o.min_cutoff_hz = 0;
  EXPECT_FALSE(OneEuroFilter::Create({true, true}, o).ok());
  o = OneEuroOptions();
  o.speed_coefficient = -1;
  EXPECT_FALSE(OneEuroFilter::Create({true, true}, o).ok());
  o = OneEuroOptions();
  o.orientation_speed_coefficient = INFINITY;
  EXPECT_FALSE(OneEuroFilter::Create({true, true}, o).ok());
  o = OneEuroOptions();
  o.derivative_cutoff_hz = NAN;
  EXPECT_FALSE(OneEuroFilter::Create({true, true}, o).ok());
  o = OneEuroOptions();
  o.max_pending_frames = 0;
  EXPECT_FALSE(OneEuroFilter::Create({true, true}, o).ok());
}

// Frames before the first observed one wait for it, but never more than max_pending_frames:
// beyond it the oldest come out as sent (nothing to estimate them from), so a track that is
// not tracked yet holds a bounded buffer; the rest take the first observed frame's value.
TEST(OneEuroFilterTest, MissingFramesBeforeTheFirstObservedOneAreBounded) {
  OneEuroOptions o;
  o.max_pending_frames = 10;
  auto f = Make(o);
  Curve c = SyntheticCurve(60, 0.01);
  c.weight.assign(c.frames(), 1);
  for (size_t k = 0; k < 30; ++k) c.weight[k] = 0;
  std::vector<StreamFrame> out;
  for (size_t k = 0; k < 30; ++k) {
    ASSERT_TRUE(f->Push(FrameOf(c, k), out).ok());
    EXPECT_EQ(f->pending(), static_cast<int64_t>(std::min<size_t>(k + 1, 10)));
  }
  ASSERT_EQ(out.size(), 20u);
  for (size_t k = 0; k < 20; ++k) EXPECT_EQ(out[k].position, FrameOf(c, k).position) << k;
  const Curve all = RunStream(*Make(o), c);  // and whole: every frame once, in order
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(all.position[3 * 19 + d], c.position[3 * 19 + d]);  // as sent
    EXPECT_EQ(all.position[3 * 20 + d], c.position[3 * 30 + d]);  // the first observed value
  }
}

TEST(OneEuroFilterTest, RealCaptureComesOutCloser) {
  const Curve clean = FreiburgXyz();
  Curve noisy = clean;
  AddNoise(noisy, 2026, 0.002, 0.5 / kDeg);
  auto f = Make(OneEuroOptions());  // the defaults
  const Curve out = RunStream(*f, noisy);
  EXPECT_LT(PositionRmse(out, clean), PositionRmse(noisy, clean));
  EXPECT_LT(AngleRms(out, clean), AngleRms(noisy, clean));
}

}  // namespace
}  // namespace posefair::testing
