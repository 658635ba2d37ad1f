// Quaternion exp/log and SO(3) Jacobians; small-angle branches avoid 0/0 and trig calls.
#include "core/quaternion.h"

#include <cmath>

namespace posefair {
namespace {

// Below this angle (or tan of the half angle) the series below are exact to double precision
// (first dropped term < 1e-17 relative) and several times cheaper than the trig calls, which
// matters because every frame of every solver iteration passes through here.
constexpr double kSeriesThreshold = 0.1;
constexpr double kSeriesThresholdSquared = kSeriesThreshold * kSeriesThreshold;

// atan(t)/t = sum (-1)^k t^2k / (2k+1), evaluated in t^2 <= 0.01 (error < 1e-18).
double AtanOverT(double t2) {
  return 1.0 +
         t2 * (-1.0 / 3 +
               t2 * (1.0 / 5 +
                     t2 * (-1.0 / 7 +
                           t2 * (1.0 / 9 +
                                 t2 * (-1.0 / 11 + t2 * (1.0 / 13 + t2 * (-1.0 / 15)))))));
}

}  // namespace

Quat Exp(const Vec3& v) {
  const double theta2 = v.squaredNorm();
  double c;  // cos(theta/2)
  double s;  // sin(theta/2)/theta
  if (theta2 < kSeriesThresholdSquared) {
    const double x = theta2 / 4;  // (theta/2)^2
    c = 1.0 - x / 2 * (1.0 - x / 12 * (1.0 - x / 30 * (1.0 - x / 56 * (1.0 - x / 90))));
    s = 0.5 * (1.0 - x / 6 * (1.0 - x / 20 * (1.0 - x / 42 * (1.0 - x / 72))));
  } else {
    const double theta = std::sqrt(theta2);
    c = std::cos(theta / 2);
    s = std::sin(theta / 2) / theta;
  }
  return Quat(c, s * v.x(), s * v.y(), s * v.z());
}

Vec3 Log(const Quat& q_in) {
  // Work on the w >= 0 representative: the shortest rotation (method.md convention).
  const double sign = q_in.w() < 0 ? -1.0 : 1.0;
  const double w = sign * q_in.w();
  const Vec3 v = sign * q_in.vec();
  const double n2 = v.squaredNorm();
  // angle = 2 atan2(|v|, w); the result is angle * v / |v|.
  if (n2 < kSeriesThresholdSquared * w * w) {
    return (2.0 / w * AtanOverT(n2 / (w * w))) * v;
  }
  const double n = std::sqrt(n2);
  return (2.0 * std::atan2(n, w) / n) * v;
}

double AngleBetween(const Quat& a, const Quat& b) { return Log(a.conjugate() * b).norm(); }

Mat3 Hat(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

double JacobianInverseCoefficient(double theta2) {
  if (theta2 < kSeriesThresholdSquared) {
    // 1/12 + t^2/720 + t^4/30240 + t^6/1209600 (next term < 3e-16 relative at t = 0.1).
    return 1.0 / 12 + theta2 * (1.0 / 720 + theta2 * (1.0 / 30240 + theta2 / 1209600));
  }
  const double theta = std::sqrt(theta2);
  // (1 + cos t) / (2 t sin t) = cot(t/2) / (2t), which tends to 0 (not 0/0) at t = pi.
  const double half = theta / 2;
  return (1.0 - half * std::cos(half) / std::sin(half)) / theta2;
}

Mat3 RightJacobianInverse(const Vec3& v) {
  const Mat3 h = Hat(v);
  return Mat3::Identity() + 0.5 * h + JacobianInverseCoefficient(v.squaredNorm()) * (h * h);
}

Mat3 LeftJacobianInverse(const Vec3& v) { return RightJacobianInverse(-v); }

Quat Canonical(const Quat& q) {
  const double lead = q.w() != 0 ? q.w() : q.x() != 0 ? q.x() : q.y() != 0 ? q.y() : q.z();
  if (lead < 0) return Quat(-q.w(), -q.x(), -q.y(), -q.z());
  return q;
}

}  // namespace posefair
