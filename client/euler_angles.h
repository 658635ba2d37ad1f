// Euler angles in any of the six Tait-Bryan orders, to and from unit quaternions, and back to
// angles continuous with the previous frame's: what skeleton files (BVH) store per joint.
#ifndef POSEFAIR_CLIENT_EULER_ANGLES_H_
#define POSEFAIR_CLIENT_EULER_ANGLES_H_

#include <array>

#include <Eigen/Geometry>

namespace posefair {

// Three distinct axes (0 = X, 1 = Y, 2 = Z) in the order a file lists them: angles
// (a1, a2, a3) mean the rotation R = R_{axis[0]}(a1) R_{axis[1]}(a2) R_{axis[2]}(a3), each
// about the already rotated frame's axis (intrinsic), which is how BVH's "Zrotation Yrotation
// Xrotation" reads (R = Rz Ry Rx).
using EulerOrder = std::array<int, 3>;

// Angles in radians, in the order's order.
using EulerAngles = std::array<double, 3>;

Eigen::Quaterniond QuaternionFromEuler(const EulerAngles& angles, const EulerOrder& order);

// Of the angle triples that give `q` (two branches, each angle modulo 2 pi), the one nearest
// `reference` (sum of squared differences), so a sequence written frame by frame has no
// +-180 degree jumps and keeps the reference's unwrapping. Near gimbal lock (the middle angle
// within 1e-6 rad of +-90 degrees) only a1 -/+ a3 is determined: a1 stays at the reference's
// and a3 takes the rest.
EulerAngles EulerNearest(const Eigen::Quaterniond& q, const EulerOrder& order,
                         const EulerAngles& reference);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_EULER_ANGLES_H_
