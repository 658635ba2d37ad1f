// exp/log, Jacobians and sign conventions of core/quaternion, including the small-angle and
// near-pi cases that the series and the w >= 0 convention exist for.
#include "core/numerics/quaternion.h"

#include <cmath>
#include <random>

#include "gtest/gtest.h"

namespace posefair {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Reference exp in long double, no series: what the series must agree with.
Quat ReferenceExp(const Vec3& v) {
  const long double t = std::sqrt(static_cast<long double>(v.squaredNorm()));
  if (t == 0) return Quat::Identity();
  const long double s = std::sin(t / 2) / t;
  return Quat(static_cast<double>(std::cos(t / 2)), static_cast<double>(s * v.x()),
              static_cast<double>(s * v.y()), static_cast<double>(s * v.z()));
}

Vec3 RandomAxis(std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

TEST(QuaternionTest, ExpMatchesReferenceAcrossTheSeriesThreshold) {
  std::mt19937 rng(1);
  for (double angle : {0.0, 1e-12, 1e-9, 1e-5, 0.05, 0.0999999, 0.1, 0.1000001, 1.0, 3.0, kPi}) {
    const Vec3 v = angle * RandomAxis(rng);
    const Quat a = Exp(v), b = ReferenceExp(v);
    EXPECT_NEAR(a.w(), b.w(), 1e-16) << angle;
    EXPECT_NEAR((a.vec() - b.vec()).norm(), 0, 1e-16 + 1e-15 * angle) << angle;
    EXPECT_NEAR(a.norm(), 1, 1e-15);
  }
}

TEST(QuaternionTest, LogInvertsExpOnTheOpenBall) {
  std::mt19937 rng(2);
  for (double angle : {1e-12, 1e-9, 1e-6, 0.01, 0.0999, 0.1001, 0.5, 2.0, 3.0, kPi - 1e-3,
                       kPi - 1e-6}) {
    const Vec3 v = angle * RandomAxis(rng);
    const Vec3 back = Log(Exp(v));
    EXPECT_LE((back - v).norm(), 1e-15 + 1e-13 * angle) << angle;
    EXPECT_TRUE(back.allFinite());
  }
}

TEST(QuaternionTest, LogPicksTheShortestRepresentative) {
  std::mt19937 rng(3);
  const Vec3 v = 0.7 * RandomAxis(rng);
  const Quat q = Exp(v);
  const Quat minus_q(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_LE((Log(minus_q) - v).norm(), 1e-15);
  // A rotation by more than pi comes back as the shorter one the other way round.
  const Vec3 axis = RandomAxis(rng);
  const Vec3 long_way = Log(Exp((2 * kPi - 0.5) * axis));
  EXPECT_NEAR(long_way.norm(), 0.5, 1e-14);
  EXPECT_NEAR(long_way.dot(axis), -0.5, 1e-14);
}

TEST(QuaternionTest, LogIsScaleFreeAndExactAtIdentity) {
  EXPECT_EQ(Log(Quat::Identity()), Vec3::Zero());
  const Quat q = Exp(Vec3(0.3, -0.1, 0.2));
  const Quat scaled(1.0007 * q.w(), 1.0007 * q.x(), 1.0007 * q.y(), 1.0007 * q.z());
  EXPECT_LE((Log(scaled) - Log(q)).norm(), 1e-15);
}

TEST(QuaternionTest, LogAtPiIsFinite) {
  const Quat half_turn(0, 0, 0, 1);
  const Vec3 v = Log(half_turn);
  EXPECT_NEAR(v.norm(), kPi, 1e-15);
  EXPECT_TRUE(v.allFinite());
}

TEST(QuaternionTest, AngleBetweenIsTheRotationAngle) {
  const Quat a = Exp(Vec3(0.1, 0.2, -0.3));
  const Quat b = a * Exp(Vec3(0, 0.25, 0));
  EXPECT_NEAR(AngleBetween(a, b), 0.25, 1e-15);
  EXPECT_NEAR(AngleBetween(b, a), 0.25, 1e-15);
}

// Jr^-1 is the derivative of log(exp(v) exp(d)) in d at 0: check by central differences, in
// the series regime, the trig regime and near pi.
TEST(QuaternionTest, RightJacobianInverseMatchesFiniteDifferences) {
  std::mt19937 rng(4);
  for (double angle : {0.0, 1e-7, 0.05, 0.11, 1.0, 2.5, kPi - 1e-2}) {
    const Vec3 v = angle * RandomAxis(rng);
    const Mat3 analytic = RightJacobianInverse(v);
    const double eps = 1e-6;
    for (int c = 0; c < 3; ++c) {
      Vec3 d = Vec3::Zero();
      d[c] = eps;
      const Vec3 fd = (Log(Exp(v) * Exp(d)) - Log(Exp(v) * Exp(-d))) / (2 * eps);
      EXPECT_LE((fd - analytic.col(c)).norm(), 1e-8) << "angle " << angle << " col " << c;
    }
    const Mat3 left = LeftJacobianInverse(v);
    for (int c = 0; c < 3; ++c) {
      Vec3 d = Vec3::Zero();
      d[c] = eps;
      const Vec3 fd = (Log(Exp(d) * Exp(v)) - Log(Exp(-d) * Exp(v))) / (2 * eps);
      EXPECT_LE((fd - left.col(c)).norm(), 1e-8) << "angle " << angle << " col " << c;
    }
  }
}

TEST(QuaternionTest, JacobianCoefficientIsContinuousAtTheSeriesThreshold) {
  const double below = JacobianInverseCoefficient(0.1 * 0.1 * (1 - 1e-12));
  const double above = JacobianInverseCoefficient(0.1 * 0.1 * (1 + 1e-12));
  EXPECT_NEAR(below, above, 1e-14);
  EXPECT_NEAR(JacobianInverseCoefficient(0), 1.0 / 12, 1e-17);
  EXPECT_NEAR(JacobianInverseCoefficient(kPi * kPi), 1 / (kPi * kPi), 1e-15);
}

TEST(QuaternionTest, CanonicalHasNonNegativeW) {
  EXPECT_GE(Canonical(Quat(-0.5, 0.5, 0.5, 0.5)).w(), 0);
  const Quat tie = Canonical(Quat(0, -1, 0, 0));
  EXPECT_EQ(tie.x(), 1);
  const Quat kept = Canonical(Quat(0.5, -0.5, 0.5, 0.5));
  EXPECT_EQ(kept.w(), 0.5);
}

}  // namespace
}  // namespace posefair
