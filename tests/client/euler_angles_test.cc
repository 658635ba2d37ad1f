// Euler angles in all six orders: quaternion round trips, the continuous choice across
// +-180 degrees, the second branch, and gimbal lock.
#include "client/euler_angles.h"

#include <cmath>
#include <random>

#include "gtest/gtest.h"

namespace posefair {
namespace {

constexpr double kPi = 3.14159265358979323846;
const EulerOrder kOrders[6] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

// An independent reading of R = Ra(a1) Rb(a2) Rc(a3): matrices multiplied out.
Eigen::Matrix3d Reference(const EulerAngles& a, const EulerOrder& o) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i) {
    const double c = std::cos(a[i]), s = std::sin(a[i]);
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    const int p = (o[i] + 1) % 3, q = (o[i] + 2) % 3;
    m(p, p) = c, m(p, q) = -s, m(q, p) = s, m(q, q) = c;
    r = r * m;
  }
  return r;
}

TEST(EulerAnglesTest, EveryOrderRoundTripsThroughQuaternions) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-kPi, kPi), mid(-kPi / 2 + 0.01, kPi / 2 - 0.01);
  for (const EulerOrder& o : kOrders) {
    for (int trial = 0; trial < 200; ++trial) {
      const EulerAngles a{u(rng), mid(rng), u(rng)};
      const Eigen::Quaterniond q = QuaternionFromEuler(a, o);
      EXPECT_LT((q.toRotationMatrix() - Reference(a, o)).norm(), 1e-14);
      // Nearest to a far-off reference that is the same rotation: the angles come back.
      const EulerAngles back = EulerNearest(q, o, a);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], a[i], 1e-12) << o[0] << o[1] << o[2];
    }
  }
}

TEST(EulerAnglesTest, KeepsTheReferencesWrapsAndBranch) {
  const EulerOrder zyx = {2, 1, 0};
  // 179 degrees then 181: written as 181, not -179.
  const EulerAngles previous{179 * kPi / 180, 0.1, 0.2};
  const EulerAngles next = EulerNearest(QuaternionFromEuler({181 * kPi / 180, 0.1, 0.2}, zyx), zyx,
                                        previous);
  EXPECT_NEAR(next[0], 181 * kPi / 180, 1e-12);
  // A middle angle beyond 90 degrees (the second branch) is kept when the reference has it.
  const EulerAngles far{0.3, 100 * kPi / 180, -0.4};
  const EulerAngles back = EulerNearest(QuaternionFromEuler(far, zyx), zyx, far);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], far[i], 1e-12);
  // Several turns: the reference's unwrapping.
  const EulerAngles turned{0.3 + 4 * kPi, 0.2, -0.1 - 2 * kPi};
  const EulerAngles t = EulerNearest(QuaternionFromEuler(turned, zyx), zyx, turned);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(t[i], turned[i], 1e-11);
}

TEST(EulerAnglesTest, GimbalLockKeepsTheFirstAngleAndTheRotation) {
  for (const EulerOrder& o : kOrders) {
    const EulerAngles locked{0.7, kPi / 2, -0.2};
    const Eigen::Quaterniond q = QuaternionFromEuler(locked, o);
    const EulerAngles reference{0.5, kPi / 2, 0.0};
    const EulerAngles e = EulerNearest(q, o, reference);
    EXPECT_NEAR(e[0], 0.5, 1e-12);
    EXPECT_LT(QuaternionFromEuler(e, o).angularDistance(q), 1e-7);
  }
}

}  // namespace
}  // namespace posefair
