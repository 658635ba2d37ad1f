// Naive reference objectives and their finite-difference gradients.
#include "tests/support/reference_objective.h"

#include <cmath>

namespace posefair::testing {
namespace {

double W(const Curve& c, size_t k) { return c.weight.empty() ? 1.0 : c.weight[k]; }

}  // namespace

double ReferencePositionObjective(const Curve& c, const std::vector<double>& x, double alpha) {
  const size_t n = c.frames();
  double f = 0;
  for (size_t k = 0; k < n; ++k) {
    if (W(c, k) == 0) continue;
    for (int d = 0; d < 3; ++d) f += W(c, k) * std::pow(c.position[3 * k + d] - x[3 * k + d], 2);
  }
  for (size_t i = 1; i + 1 < n; ++i) {
    const double h0 = c.time[i] - c.time[i - 1], h1 = c.time[i + 1] - c.time[i];
    for (int d = 0; d < 3; ++d) {
      const double dd = 2 / (h0 + h1) *
                        ((x[3 * (i + 1) + d] - x[3 * i + d]) / h1 -
                         (x[3 * i + d] - x[3 * (i - 1) + d]) / h0);
      f += alpha * dd * dd;
    }
  }
  return f;
}

double ReferenceOrientationObjective(const Curve& c, const std::vector<double>& x, double beta) {
  const size_t n = c.frames();
  auto xq = [&](size_t k) { return LoadQuat(&x[4 * k]); };
  double g = 0;
  for (size_t k = 0; k < n; ++k) {
    if (W(c, k) == 0) continue;
    g += W(c, k) * Log(c.q(k).inverse() * xq(k)).squaredNorm();
  }
  for (size_t i = 1; i + 1 < n; ++i) {
    const double h0 = c.time[i] - c.time[i - 1], h1 = c.time[i + 1] - c.time[i];
    const Vec3 w1 = Log(xq(i).inverse() * xq(i + 1)) / h1;
    const Vec3 w0 = Log(xq(i - 1).inverse() * xq(i)) / h0;
    g += beta * (2 / (h0 + h1) * (w1 - w0)).squaredNorm();
  }
  return g;
}

std::vector<double> FiniteDifferencePositionGradient(const Curve& c, const std::vector<double>& x,
                                                     double alpha, double step) {
  std::vector<double> g(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    std::vector<double> a = x, b = x;
    a[i] += step;
    b[i] -= step;
    g[i] = (ReferencePositionObjective(c, a, alpha) - ReferencePositionObjective(c, b, alpha)) /
           (2 * step);
  }
  return g;
}

std::vector<double> FiniteDifferenceOrientationGradient(const Curve& c,
                                                        const std::vector<double>& x, double beta,
                                                        double step) {
  std::vector<double> g(3 * c.frames());
  for (size_t k = 0; k < c.frames(); ++k) {
    for (int d = 0; d < 3; ++d) {
      Vec3 e = Vec3::Zero();
      e[d] = step;
      std::vector<double> a = x, b = x;
      StoreQuat(LoadQuat(&x[4 * k]) * Exp(e), &a[4 * k]);
      StoreQuat(LoadQuat(&x[4 * k]) * Exp(-e), &b[4 * k]);
      g[3 * k + d] = (ReferenceOrientationObjective(c, a, beta) -
                      ReferenceOrientationObjective(c, b, beta)) /
                     (2 * step);
    }
  }
  return g;
}

double NormOf(const std::vector<double>& v) {
  double s = 0;
  for (double e : v) s += e * e;
  return std::sqrt(s);
}

}  // namespace posefair::testing
