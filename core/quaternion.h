// Quaternion toolkit for the fairing objectives: exp/log of rotation vectors (eq. 5), the
// shortest-path convention of method.md, and the SO(3) Jacobians of log used by the solvers.
#ifndef POSEFAIR_CORE_QUATERNION_H_
#define POSEFAIR_CORE_QUATERNION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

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

}  // namespace posefair

#endif  // POSEFAIR_CORE_QUATERNION_H_
