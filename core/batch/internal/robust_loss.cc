// The scale estimate and the Huber/Cauchy IRLS factors.
#include "core/batch/internal/robust_loss.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include "core/numerics/quaternion.h"

namespace posefair {

namespace {

double Median(std::vector<double>& v) {
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// median |v . r| / 0.6745 along the principal axis v of the residuals' scatter with the largest
// variance, each residual weighted min(1, c / |r|)^2 with c = kHuberThreshold x the isotropic
// sigma (so that glitches do not turn it).
double NoisiestAxisScale(const std::vector<Vec3>& r, double isotropic_sigma) {
  const double c = kHuberThreshold * isotropic_sigma;
  Mat3 scatter = Mat3::Zero();
  for (const Vec3& v : r) {
    const double n = v.norm();
    const double w = n > c ? (c / n) * (c / n) : 1.0;
    scatter.noalias() += w * v * v.transpose();
  }
  // Eigenvalues ascending: the last column is the noisiest axis.
  const Vec3 axis = Eigen::SelfAdjointEigenSolver<Mat3>(scatter).eigenvectors().col(2);
  std::vector<double> along(r.size());
  for (size_t k = 0; k < r.size(); ++k) along[k] = std::abs(axis.dot(r[k]));
  return Median(along) / kHalfNormalMedian;
}

}  // namespace

double RobustScale(absl::Span<const double> r, absl::Span<const double> base,
                   double trace_fraction) {
  const size_t frames = r.size() / 3;
  const auto observed = [&](size_t k) { return base.empty() || base[k] > 0; };
  const auto residual = [&](size_t k) { return Eigen::Map<const Vec3>(&r[3 * k]); };
  std::vector<double> length;
  length.reserve(frames);
  for (size_t k = 0; k < frames; ++k) {
    if (observed(k)) length.push_back(residual(k).norm());
  }
  if (length.empty()) return 0;
  const double isotropic = Median(length) / kChi3Median;
  const size_t stride = std::max<size_t>(1, length.size() / kAxisScaleSamples);
  std::vector<Vec3> sample;
  sample.reserve(length.size() / stride + 1);
  for (size_t k = 0, seen = 0; k < frames; ++k) {
    if (observed(k) && seen++ % stride == 0) sample.push_back(residual(k));
  }
  const double sigma = std::max(isotropic, NoisiestAxisScale(sample, isotropic));
  const double keep = std::max(1e-3, 1 - trace_fraction);
  return sigma / std::sqrt(keep);
}

double OutlierThreshold(RobustLoss loss, double sigma) {
  switch (loss) {
    case RobustLoss::kHuber:
      return 2 * kHuberThreshold * sigma;
    case RobustLoss::kCauchy:
      return kCauchyThreshold * sigma;
    case RobustLoss::kNone:
      break;
  }
  return 0;
}

double RobustFactor(RobustLoss loss, double r, double sigma) {
  const double c = sigma * (loss == RobustLoss::kHuber ? kHuberThreshold : kCauchyThreshold);
  if (!(c > 0)) return 1;
  if (loss == RobustLoss::kHuber) return r > c ? c / r : 1.0;
  const double s = r / c;
  return 1 / (1 + s * s);
}

RobustWeights ReweightFrames(RobustLoss loss, absl::Span<const double> r,
                             absl::Span<const double> base, double sigma) {
  RobustWeights out;
  out.weight.resize(r.size());
  const double outlier = OutlierThreshold(loss, sigma);
  for (size_t k = 0; k < r.size(); ++k) {
    const double b = base.empty() ? 1.0 : base[k];
    double factor = 1;
    if (b > 0 && sigma > 0) {
      factor = RobustFactor(loss, r[k], sigma);
      if (r[k] > outlier) out.outliers.push_back(static_cast<int64_t>(k));
    }
    out.weight[k] = b * factor;
  }
  return out;
}

}  // namespace posefair
