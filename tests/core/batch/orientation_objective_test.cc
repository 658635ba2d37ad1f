// The rows SweepOrientation hands to a sink, against the independent reference objective of
// eq. (23): the exact Hessian's quadratic form is the objective's second derivative along
// x exp(t v); the default rows are exact for the distance term and Gauss-Newton's with the
// [e]x cross term for the energy.
#include "core/batch/internal/orientation_objective.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "core/numerics/internal/timeline.h"
#include "gtest/gtest.h"
#include "tests/support/reference_objective.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

// Keeps every row the sweep hands over, asking for the exact Hessian or not.
class RowCollector : public OrientationRowSink {
 public:
  RowCollector(int64_t m, bool exact) : rows_(m), exact_(exact) {}
  void Row(int64_t j, const Vec3&, BlockBandRow& row) override { rows_[j] = row; }
  OrientationRows rows() const override {
    return exact_ ? OrientationRows::kExact : OrientationRows::kGaussNewton;
  }

  // v^T H v over the band (3 per instant).
  double QuadraticForm(const std::vector<double>& v) const {
    const int64_t m = static_cast<int64_t>(rows_.size());
    auto at = [&v](int64_t j) { return Eigen::Map<const Vec3>(&v[3 * j]); };
    double sum = 0;
    for (int64_t j = 0; j < m; ++j) {
      sum += at(j).dot(rows_[j].diag * at(j));
      if (j >= 1) sum += 2 * at(j).dot(rows_[j].sub1 * at(j - 1));
      if (j >= 2) sum += 2 * at(j).dot(rows_[j].sub2 * at(j - 2));
    }
    return sum;
  }

 private:
  std::vector<BlockBandRow> rows_;
  bool exact_;
};

// A noisy 100 Hz rotation and a point near its smooth part (a turn of 1e-3 rad on top), where
// the Hessian is checked; v smooth (a low-frequency turn) or rough (independent per instant).
struct Case {
  Curve data;
  std::vector<double> x;
};

Case MakeCase(unsigned seed) {
  Case c{SyntheticCurve(400, 0.01, false, true), {}};
  c.x = c.data.orientation;
  AddNoise(c.data, seed, 0, 0.01);
  for (size_t j = 0; j < c.data.frames(); ++j) {
    const Vec3 d(1e-3 * std::sin(0.05 * j), 1e-3 * std::cos(0.03 * j), 0);
    StoreQuat(LoadQuat(&c.x[4 * j]) * Exp(d), &c.x[4 * j]);
  }
  return c;
}

std::vector<double> Direction(size_t m, bool smooth, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> v(3 * m);
  for (size_t i = 0; i < v.size(); ++i) v[i] = smooth ? std::sin(0.02 * i + (i % 3)) : n(rng);
  return v;
}

// d^2/dt^2 of the reference objective at x exp(t v), t = 0, by a fourth-order stencil.
double SecondDerivative(const Curve& data, const std::vector<double>& x,
                        const std::vector<double>& v, double beta) {
  auto at = [&](double t) {
    std::vector<double> y = x;
    for (size_t j = 0; j < data.frames(); ++j) {
      StoreQuat(LoadQuat(&x[4 * j]) * Exp(t * Vec3(v[3 * j], v[3 * j + 1], v[3 * j + 2])),
                &y[4 * j]);
    }
    return ReferenceOrientationObjective(data, y, beta);
  };
  const double e = 1e-3;
  return (-at(2 * e) + 16 * at(e) - 30 * at(0) + 16 * at(-e) - at(-2 * e)) / (12 * e * e);
}

double RelativeError(const Case& c, double beta, bool exact, bool smooth, unsigned seed) {
  const Timeline tl(c.data.time);
  const OrientationProblem p{&tl, c.data.orientation, {}, beta};
  RowCollector rows(tl.size(), exact);
  SweepOrientation(p, c.x, &rows);
  const std::vector<double> v = Direction(c.data.frames(), smooth, seed);
  const double truth = SecondDerivative(c.data, c.x, v, beta);
  return std::abs(rows.QuadraticForm(v) - truth) / std::abs(truth);
}

TEST(OrientationObjectiveTest, ExactHessianIsTheSecondDerivative) {
  for (unsigned seed : {1u, 2u}) {
    const Case c = MakeCase(seed);
    for (double beta : {1e-8, 1e-6, 1e-4}) {  // ~14, 4.5 and 1.4 Hz at 100 Hz
      for (bool smooth : {false, true}) {
        EXPECT_LT(RelativeError(c, beta, /*exact=*/true, smooth, seed), 1e-8)
            << "seed " << seed << ", beta " << beta << (smooth ? ", smooth" : ", rough");
      }
    }
  }
}

TEST(OrientationObjectiveTest, DefaultRowsAreExactForTheDistanceAlone) {
  const Case c = MakeCase(3);
  for (bool smooth : {false, true}) {
    EXPECT_LT(RelativeError(c, 0, /*exact=*/false, smooth, 3), 1e-9) << smooth;
  }
  // With the energy, the u-linear terms the default rows leave out are what smooth directions
  // see (1.7e-5 here, a thousand times the exact rows' error), and next to nothing to rough ones.
  const double smooth = RelativeError(c, 1e-4, /*exact=*/false, /*smooth=*/true, 3);
  const double rough = RelativeError(c, 1e-4, /*exact=*/false, /*smooth=*/false, 3);
  std::printf("default rows at beta 1e-4: %.3g (smooth), %.3g (rough)\n", smooth, rough);
  EXPECT_GT(smooth, 1e-6);
  EXPECT_LT(rough, 1e-7);
}

}  // namespace
}  // namespace posefair::testing
