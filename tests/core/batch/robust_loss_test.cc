// The robust scale recovers the noise's sigma from residuals (also with outliers, a fit's share
// removed, and anisotropic noise: its noisiest axis), and the Huber and Cauchy factors are
// psi(r) / r with outliers listed.
#include "core/batch/internal/robust_loss.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "gtest/gtest.h"
#include "core/numerics/quaternion.h"

namespace posefair {
namespace {

// n residual vectors (3 doubles each) of isotropic Gaussian noise.
std::vector<double> Residuals(int n, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, sigma);
  std::vector<double> r(3 * n);
  for (double& v : r) v = g(rng);
  return r;
}

TEST(RobustLossTest, ScaleIsTheNoiseSigmaEvenWithOutliers) {
  std::vector<double> r = Residuals(20000, 0.002, 1);
  EXPECT_NEAR(RobustScale(r, {}, 0), 0.002, 0.00005);
  // 2% glitches of 25 sigma, along one axis: they neither raise the scale nor turn its axes.
  for (size_t k = 0; k < r.size() / 3; k += 50) r[3 * k] = 0.05;
  EXPECT_NEAR(RobustScale(r, {}, 0), 0.002, 0.0001);
  // Residuals of a fit with T/N = 0.36 are shorter by sqrt(1 - 0.36) = 0.8.
  std::vector<double> fitted = Residuals(20000, 0.0016, 2);
  EXPECT_NEAR(RobustScale(fitted, {}, 0.36), 0.002, 0.00006);
  // Frames of base weight 0 do not count.
  std::vector<double> base(r.size() / 3, 1.0);
  for (size_t k = 0; k < base.size(); k += 2) r[3 * k + 1] = 1.0, base[k] = 0;
  EXPECT_NEAR(RobustScale(r, base, 0), 0.002, 0.0002);
  EXPECT_EQ(RobustScale({}, {}, 0), 0);
}

// Anisotropic noise, its axes turned away from the coordinate axes: sigma is the noisiest
// axis's deviation, so clean frames are outliers at most at the isotropic rate. Measured by
// the isotropic rule alone (median |r| / 1.538), sigma fell to 0.44 of the noisiest axis's with
// noise along one axis, and 1.4% of clean frames lay beyond the outlier threshold.
TEST(RobustLossTest, ScaleIsTheNoisiestAxisOfAnisotropicNoise) {
  const Mat3 turn = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (const Vec3& deviation : {Vec3(0.002, 0.002, 0.006), Vec3(0, 0, 0.005),
                               Vec3(0.001, 0.002, 0.004)}) {
    const int n = 50000;
    std::vector<double> r(3 * n), length(n);
    for (int k = 0; k < n; ++k) {
      const Vec3 v = turn * Vec3(deviation[0] * g(rng), deviation[1] * g(rng),
                                 deviation[2] * g(rng));
      std::copy_n(v.data(), 3, &r[3 * k]);
      length[k] = v.norm();
    }
    const double sigma = RobustScale(r, {}, 0);
    EXPECT_NEAR(sigma, deviation.maxCoeff(), 0.03 * deviation.maxCoeff()) << deviation.transpose();
    const RobustWeights w = ReweightFrames(RobustLoss::kHuber, length, {}, sigma);
    EXPECT_EQ(w.outliers.size(), 0u) << deviation.transpose() << ", sigma " << sigma;
  }
}

TEST(RobustLossTest, HuberAndCauchyFactors) {
  const double sigma = 0.01;
  const std::vector<double> r = {0.0, 0.02, 0.027, 0.05, 0.2, 1.0};
  const std::vector<double> base = {1, 1, 2, 1, 1, 0};
  const RobustWeights h = ReweightFrames(RobustLoss::kHuber, r, base, sigma);
  const double c = kHuberThreshold * sigma;
  EXPECT_DOUBLE_EQ(h.weight[0], 1);
  EXPECT_DOUBLE_EQ(h.weight[1], 1);
  EXPECT_DOUBLE_EQ(h.weight[2], 2);  // below the threshold: full weight, times the base
  EXPECT_DOUBLE_EQ(h.weight[3], c / 0.05);
  EXPECT_DOUBLE_EQ(h.weight[4], c / 0.2);
  EXPECT_DOUBLE_EQ(h.weight[5], 0);  // missing stays missing
  EXPECT_EQ(h.outliers, std::vector<int64_t>({4}));  // only 0.2 m lost half its weight
  const RobustWeights k = ReweightFrames(RobustLoss::kCauchy, r, base, sigma);
  const double cc = kCauchyThreshold * sigma;
  for (size_t i = 0; i + 1 < r.size(); ++i) {
    EXPECT_DOUBLE_EQ(k.weight[i], base[i] / (1 + (r[i] / cc) * (r[i] / cc))) << i;
  }
  EXPECT_EQ(k.outliers, std::vector<int64_t>({3, 4}));
  // A noise-free fit (sigma 0) leaves the weights alone.
  EXPECT_EQ(ReweightFrames(RobustLoss::kHuber, r, {}, 0).weight, std::vector<double>(6, 1.0));
}

}  // namespace
}  // namespace posefair
