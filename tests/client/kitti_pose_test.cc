// KITTI poses: rotation matrices to quaternions and back (the nearest rotation, orthonormal on
// the way out), refusals of what is no rotation, and times files.
#include "client/kitti_pose.h"

#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace posefair {
namespace {


Eigen::Quaterniond RandomQuaternion(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

TEST(KittiPoseTest, MatrixAndQuaternionRoundTrip) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond q = RandomQuaternion(rng);
    const double wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
    double r[9], back[4];
    RotationMatrixFromQuaternion(wxyz, r);
    const Eigen::Matrix3d m = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
    EXPECT_LT((m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(m.determinant(), 1, 1e-12);
    EXPECT_LT((m - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 4e-15);
    ASSERT_THAT(QuaternionFromRotationMatrix(r, back), IsOk());
    // The same rotation (q and -q are one).
    const double dot = wxyz[0] * back[0] + wxyz[1] * back[1] + wxyz[2] * back[2] +
                       wxyz[3] * back[3];
    EXPECT_NEAR(std::abs(dot), 1, 1e-13);
  }
}

TEST(KittiPoseTest, APrintedMatrixBecomesTheNearestRotation) {
  std::mt19937 rng(2);
  const Eigen::Quaterniond q = RandomQuaternion(rng);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> m = q.toRotationMatrix();
  for (int i = 0; i < 9; ++i) m.data()[i] = std::round(m.data()[i] * 1e6) / 1e6;  // %.6f
  double out[4];
  ASSERT_THAT(QuaternionFromRotationMatrix(m.data(), out), IsOk());
  const Eigen::Quaterniond got(out[0], out[1], out[2], out[3]);
  EXPECT_LT(got.angularDistance(q), 2e-6);
}

TEST(KittiPoseTest, WhatIsNoRotationIsRefused) {
  double scaled[9] = {2, 0, 0, 0, 2, 0, 0, 0, 2};
  double mirror[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1};
  double nan[9] = {1, 0, 0, 0, 1, 0, 0, 0, std::nan("")};
  double out[4];
  EXPECT_THAT(QuaternionFromRotationMatrix(scaled, out),
              StatusIs(absl::StatusCode::kInvalidArgument, "not orthonormal"));
  EXPECT_THAT(QuaternionFromRotationMatrix(mirror, out),
              StatusIs(absl::StatusCode::kInvalidArgument, "det -1"));
  EXPECT_THAT(QuaternionFromRotationMatrix(nan, out),
              StatusIs(absl::StatusCode::kInvalidArgument, "not orthonormal"));
}

TEST(KittiPoseTest, TimesFiles) {
  absl::StatusOr<std::vector<double>> t = ParseTimes("0.000000e+00\n1.036400e-01\n\n2.072800e-01\n");
  ASSERT_THAT(t, IsOk());
  EXPECT_EQ(*t, (std::vector<double>{0, 0.10364, 0.20728}));
  EXPECT_THAT(ParseTimes("0.0\nsoon\n"), StatusIs(absl::StatusCode::kInvalidArgument, "line 2"));
}

}  // namespace
}  // namespace posefair
