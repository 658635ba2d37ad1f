// Tait-Bryan decomposition for R = Ri(a1) Rj(a2) Rk(a3), (i, j, k) a permutation of the axes
// with parity s (+1 for XYZ, YZX, ZXY): a2 = asin(s R_ik), a1 = atan2(-s R_jk, R_kk),
// a3 = atan2(-s R_ij, R_ii) (Shoemake, "Euler angle conversion", Graphics Gems IV, 1994).
#include "client/euler_angles.h"

#include <algorithm>
#include <cmath>

namespace posefair {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGimbalCosine = 1e-6;

Eigen::Vector3d Axis(int a) { return Eigen::Vector3d::Unit(a); }

int Parity(const EulerOrder& o) { return (o[1] - o[0] + 3) % 3 == 1 ? 1 : -1; }

// `angle` plus the multiple of 2 pi that brings it nearest `reference`.
double Unwrap(double angle, double reference) {
  return angle + 2 * kPi * std::round((reference - angle) / (2 * kPi));
}

double Distance2(const EulerAngles& a, const EulerAngles& b) {
  double s = 0;
  for (int i = 0; i < 3; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return s;
}

// The rotation about axis k of a matrix that is one: its angle.
double AngleAbout(const Eigen::Matrix3d& m, int k) {
  const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  return std::atan2(m(k2, k1), m(k1, k1));
}

}  // namespace

Eigen::Quaterniond QuaternionFromEuler(const EulerAngles& a, const EulerOrder& order) {
  return Eigen::AngleAxisd(a[0], Axis(order[0])) * Eigen::AngleAxisd(a[1], Axis(order[1])) *
         Eigen::AngleAxisd(a[2], Axis(order[2]));
}

EulerAngles EulerNearest(const Eigen::Quaterniond& q, const EulerOrder& order,
                         const EulerAngles& reference) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const int i = order[0], j = order[1], k = order[2];
  const double s = Parity(order);
  const double a2 = std::asin(std::clamp(s * r(i, k), -1.0, 1.0));
  if (std::cos(a2) < kGimbalCosine) {
    // a1 is free: keep the reference's, and a3 is what remains of R about axis k.
    EulerAngles out{reference[0], a2, 0};
    const Eigen::Matrix3d rest =
        (Eigen::AngleAxisd(out[0], Axis(i)) * Eigen::AngleAxisd(a2, Axis(j))).toRotationMatrix();
    out[2] = Unwrap(AngleAbout(rest.transpose() * r, k), reference[2]);
    out[1] = Unwrap(a2, reference[1]);
    return out;
  }
  const double a1 = std::atan2(-s * r(j, k), r(k, k));
  const double a3 = std::atan2(-s * r(i, j), r(i, i));
  // The other branch: (a1 + pi, pi - a2, a3 + pi) is the same rotation.
  const EulerAngles branches[2] = {{a1, a2, a3}, {a1 + kPi, kPi - a2, a3 + kPi}};
  EulerAngles best{};
  double best_distance = INFINITY;
  for (const EulerAngles& b : branches) {
    const EulerAngles u{Unwrap(b[0], reference[0]), Unwrap(b[1], reference[1]),
                        Unwrap(b[2], reference[2])};
    if (const double d = Distance2(u, reference); d < best_distance) best = u, best_distance = d;
  }
  return best;
}

}  // namespace posefair
