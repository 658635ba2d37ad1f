// The scale estimate and the Huber/Cauchy IRLS factors.
#include "core/batch/internal/robust_loss.h"

#include <algorithm>
#include <cmath>

namespace posefair {

double RobustScale(absl::Span<const double> r, absl::Span<const double> base,
                   double trace_fraction) {
  std::vector<double> observed;
  observed.reserve(r.size());
  for (size_t k = 0; k < r.size(); ++k) {
    if (base.empty() || base[k] > 0) observed.push_back(r[k]);
  }
  if (observed.empty()) return 0;
  auto mid = observed.begin() + observed.size() / 2;
  std::nth_element(observed.begin(), mid, observed.end());
  const double keep = std::max(1e-3, 1 - trace_fraction);
  return *mid / kChi3Median / std::sqrt(keep);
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
