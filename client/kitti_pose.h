// KITTI odometry poses: one row-major 3x4 matrix [R | t] per line, and the separate times that
// the format leaves out (a times.txt of one number per line, or a known rate).
#ifndef POSEFAIR_CLIENT_KITTI_POSE_H_
#define POSEFAIR_CLIENT_KITTI_POSE_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace posefair {

// Field order of a pose line: r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz.
inline constexpr int kKittiFields = 12;
inline constexpr int kKittiTranslationFields[3] = {3, 7, 11};
inline constexpr int kKittiRotationFields[9] = {0, 1, 2, 4, 5, 6, 8, 9, 10};

// A rotation matrix is refused when |R^T R - I| (largest entry) exceeds this, or det R < 0:
// printed matrices are orthonormal to their digits (KITTI's 6-7 significant ones give ~1e-6).
inline constexpr double kMaxOrthonormalityError = 1e-3;

// The unit quaternion (w, x, y, z) of the rotation nearest to the row-major `r` (9 entries;
// the polar factor, by SVD), or InvalidArgument saying how far from a rotation it is.
absl::Status QuaternionFromRotationMatrix(const double* r, double* wxyz);

// The row-major rotation matrix of the unit quaternion (w, x, y, z); orthonormal to rounding.
void RotationMatrixFromQuaternion(const double* wxyz, double* r);

// Where a file without timestamps takes its frames' times from.
struct FrameTimes {
  // One time in seconds per pose line (KITTI's times.txt), or empty.
  std::vector<double> seconds;
  // Otherwise frame k is at k / rate_hz (> 0).
  double rate_hz = 0;
};

// A times file: one number of seconds per non-empty line ("0.000000e+00" as KITTI writes
// them). Errors name the line.
absl::StatusOr<std::vector<double>> ParseTimes(absl::string_view text);
absl::StatusOr<std::vector<double>> ReadTimesFile(const std::string& path);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_KITTI_POSE_H_
