// Quaternion toolkit for the fairing objectives: exp/log of rotation vectors (eq. 5), the
// shortest-path convention of docs/method.md, and the SO(3) Jacobians of log used by the solvers.
#ifndef POSEFAIR_CORE_NUMERICS_QUATERNION_H_
#define POSEFAIR_CORE_NUMERICS_QUATERNION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace posefair {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

// exp(v) = (cos(|v|/2), v/|v| sin(|v|/2)), eq. (5): v is axis * angle in radians. Uses a
// Taylor series below 0.1 rad, exact to double precision, so exp(0) has no 0/0.
Quat Exp(const Vec3& v);

// Inverse of Exp on the representative with w >= 0, so the angle |Log(q)| lies in [0, pi] and
// Log(a.conjugate() * b) is the shortest rotation from a to b. q need not be unit (the angle is
// scale-free) but must be non-zero. Series near the identity, finite at pi.
Vec3 Log(const Quat& q);

// dist(a, b) = |log(a^-1 b)|, eq. (7): the rotation angle between a and b, in [0, pi].
double AngleBetween(const Quat& a, const Quat& b);

// The skew matrix [v]x with [v]x u = v x u.
Mat3 Hat(const Vec3& v);

// Jr^-1(v): log(exp(v) exp(d)) = v + Jr^-1(v) d + O(|d|^2). Finite on |v| <= pi.
Mat3 RightJacobianInverse(const Vec3& v);

// Jl^-1(v) = Jr^-1(-v): log(exp(d) exp(v)) = v + Jl^-1(v) d + O(|d|^2).
Mat3 LeftJacobianInverse(const Vec3& v);

// The coefficient k(theta) of [v]x^2 in Jr^-1(v) = I + [v]x/2 + k [v]x^2, as a function of
// theta^2 = |v|^2 (so callers need no square root): 1/theta^2 - (1+cos)/(2 theta sin).
double JacobianInverseCoefficient(double theta_squared);

// Packed quaternions on the wire and in core spans are (w, x, y, z), scalar first.
inline Quat LoadQuat(const double* p) { return Quat(p[0], p[1], p[2], p[3]); }
inline void StoreQuat(const Quat& q, double* p) {
  p[0] = q.w();
  p[1] = q.x();
  p[2] = q.y();
  p[3] = q.z();
}

// q or -q, whichever has w >= 0 (ties on w == 0 broken on the first non-zero of x, y, z) so
// that equal rotations get bitwise-equal representatives.
Quat Canonical(const Quat& q);

// ---- Implementation (inline: these sit on every solver's innermost loop, and out-of-line calls
// serialise chains the CPU could otherwise overlap).

namespace quaternion_internal {

// Below this angle (or tan of the half angle) the series below are exact to double precision
// (first dropped term < 1e-17 relative) and several times cheaper than the trig calls, which
// matters because every frame of every solver iteration passes through here.
inline constexpr double kSeriesThreshold = 0.1;
inline constexpr double kSeriesThresholdSquared = kSeriesThreshold * kSeriesThreshold;

// atan(t)/t = sum (-1)^k t^2k / (2k+1), evaluated in t^2 <= 0.01 (error < 1e-18).
inline double AtanOverT(double t2) {
  return 1.0 +
         t2 * (-1.0 / 3 +
               t2 * (1.0 / 5 +
                     t2 * (-1.0 / 7 + t2 * (1.0 / 9 + t2 * (-1.0 / 11 +
                                                            t2 * (1.0 / 13 + t2 * (-1.0 / 15)))))));
}

}  // namespace quaternion_internal

inline Quat Exp(const Vec3& v) {
  const double theta2 = v.squaredNorm();
  double c;  // cos(theta/2)
  double s;  // sin(theta/2)/theta
  if (theta2 < quaternion_internal::kSeriesThresholdSquared) {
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

inline Vec3 Log(const Quat& q_in) {
  // Work on the w >= 0 representative: the shortest rotation (docs/method.md convention).
  const double sign = q_in.w() < 0 ? -1.0 : 1.0;
  const double w = sign * q_in.w();
  const Vec3 v = sign * q_in.vec();
  const double n2 = v.squaredNorm();
  // angle = 2 atan2(|v|, w); the result is angle * v / |v|.
  if (n2 < quaternion_internal::kSeriesThresholdSquared * w * w) {
    return (2.0 / w * quaternion_internal::AtanOverT(n2 / (w * w))) * v;
  }
  const double n = std::sqrt(n2);
  return (2.0 * std::atan2(n, w) / n) * v;
}

inline double AngleBetween(const Quat& a, const Quat& b) { return Log(a.conjugate() * b).norm(); }

inline Mat3 Hat(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

inline double JacobianInverseCoefficient(double theta2) {
  if (theta2 < quaternion_internal::kSeriesThresholdSquared) {
    // 1/12 + t^2/720 + t^4/30240 + t^6/1209600 (next term < 3e-16 relative at t = 0.1).
    return 1.0 / 12 + theta2 * (1.0 / 720 + theta2 * (1.0 / 30240 + theta2 / 1209600));
  }
  const double theta = std::sqrt(theta2);
  // (1 + cos t) / (2 t sin t) = cot(t/2) / (2t), which tends to 0 (not 0/0) at t = pi.
  const double half = theta / 2;
  return (1.0 - half * std::cos(half) / std::sin(half)) / theta2;
}

inline Mat3 RightJacobianInverse(const Vec3& v) {
  const Mat3 h = Hat(v);
  return Mat3::Identity() + 0.5 * h + JacobianInverseCoefficient(v.squaredNorm()) * (h * h);
}

inline Mat3 LeftJacobianInverse(const Vec3& v) { return RightJacobianInverse(-v); }

inline Quat Canonical(const Quat& q) {
  const double lead = q.w() != 0 ? q.w() : q.x() != 0 ? q.x() : q.y() != 0 ? q.y() : q.z();
  if (lead < 0) return Quat(-q.w(), -q.x(), -q.y(), -q.z());
  return q;
}

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_QUATERNION_H_
