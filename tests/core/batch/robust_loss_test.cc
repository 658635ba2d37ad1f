// The robust scale recovers the noise's sigma from residual lengths (also with outliers and a
// fit's share removed), and the Huber and Cauchy factors are psi(r) / r with outliers listed.
#include "core/batch/internal/robust_loss.h"

#include <cmath>
#include <random>

#include "gtest/gtest.h"

namespace posefair {
namespace {

std::vector<double> Chi3Lengths(int n, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, sigma);
  std::vector<double> r(n);
  for (double& v : r) {
    const double x = g(rng), y = g(rng), z = g(rng);
    v = std::sqrt(x * x + y * y + z * z);
  }
  return r;
}

TEST(RobustLossTest, ScaleIsTheNoiseSigmaEvenWithOutliers) {
  std::vector<double> r = Chi3Lengths(20000, 0.002, 1);
  EXPECT_NEAR(RobustScale(r, {}, 0), 0.002, 0.00005);
  for (size_t k = 0; k < r.size(); k += 50) r[k] = 0.05;  // 2% glitches of 25 sigma
  EXPECT_NEAR(RobustScale(r, {}, 0), 0.002, 0.0001);
  // Residuals of a fit with T/N = 0.36 are shorter by sqrt(1 - 0.36) = 0.8.
  std::vector<double> fitted = Chi3Lengths(20000, 0.0016, 2);
  EXPECT_NEAR(RobustScale(fitted, {}, 0.36), 0.002, 0.00006);
  // Frames of base weight 0 do not count.
  std::vector<double> base(r.size(), 1.0);
  for (size_t k = 0; k < r.size(); k += 2) r[k] = 1.0, base[k] = 0;
  EXPECT_NEAR(RobustScale(r, base, 0), 0.002, 0.0002);
  EXPECT_EQ(RobustScale({}, {}, 0), 0);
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
