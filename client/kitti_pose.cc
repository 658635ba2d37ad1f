// Rotation matrices to quaternions and back, and KITTI's times files.
#include "client/kitti_pose.h"

#include <charconv>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/file_io.h"

namespace posefair {

absl::Status QuaternionFromRotationMatrix(const double* r, double* wxyz) {
  const Eigen::Matrix3d m = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
  const double error = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(error <= kMaxOrthonormalityError) || !(m.determinant() > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("the rotation is not orthonormal (|R^T R - I| = ", error, ", det ",
                     m.determinant(), "; at most ", kMaxOrthonormalityError, " and det > 0)"));
  }
  // The polar factor U V^T is the rotation nearest to m (Frobenius); det > 0 keeps it proper.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Quaterniond q(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()));
  const Eigen::Quaterniond u = q.normalized();
  wxyz[0] = u.w(), wxyz[1] = u.x(), wxyz[2] = u.y(), wxyz[3] = u.z();
  return absl::OkStatus();
}

void RotationMatrixFromQuaternion(const double* wxyz, double* r) {
  const Eigen::Matrix3d m =
      Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized().toRotationMatrix();
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> out(r);
  out = m;
}

absl::StatusOr<std::vector<double>> ParseTimes(absl::string_view text) {
  std::vector<double> times;
  int line_number = 0;
  text.remove_prefix(ByteOrderMarkSize(text));
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    double t;
    const auto r = std::from_chars(line.data(), line.data() + line.size(), t);
    if (r.ec != std::errc() || r.ptr != line.data() + line.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("line ", line_number, ": '", line, "' is not a time in seconds"));
    }
    times.push_back(t);
  }
  return times;
}

absl::StatusOr<std::vector<double>> ReadTimesFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  absl::StatusOr<std::vector<double>> times = ParseTimes(ss.str());
  if (!times.ok()) {
    return absl::Status(times.status().code(), absl::StrCat(path, ": ", times.status().message()));
  }
  return times;
}

}  // namespace posefair
