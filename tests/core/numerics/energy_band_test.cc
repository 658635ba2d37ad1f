// The band W + alpha D2^T D2 of eq. (22) as FactorEnergyBand(Forward) factors it, against a dense
// Eigen solve of the same matrix built from its definition, on every kind of timeline.
#include "core/numerics/internal/energy_band.h"

#include <random>
#include <vector>

#include "Eigen/Dense"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace posefair {
namespace {

// A track's times and per-frame weights (empty: all 1) with 3 values a frame.
struct Case {
  std::string name;
  std::vector<double> time, weight, data;
};

Case MakeCase(const std::string& name, int frames, double jitter, bool weighted, bool repeats,
              std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Case c{name, {}, {}, {}};
  double t = 0;
  for (int k = 0; k < frames; ++k) {
    if (!(repeats && k % 5 == 3)) t += 0.01 * (1 + jitter * u(rng));
    c.time.push_back(t);
    if (weighted) c.weight.push_back(k % 7 == 2 ? 0.0 : 0.5 + 0.5 * std::abs(u(rng)));
    for (int d = 0; d < 3; ++d) c.data.push_back(u(rng));
  }
  return c;
}

// x minimising sum_k w_k |x_{j(k)} - p_k|^2 + alpha |D2 x|^2 by a dense solve, D2 written from
// the divided differences' definition: 2 / (h0 + h1) (x_{i+1} / h1 - x_i (1/h0 + 1/h1) + x_{i-1} / h0).
Eigen::MatrixXd DenseSolve(const Case& c, const Timeline& tl, double alpha) {
  const int m = static_cast<int>(tl.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m, m), rhs = Eigen::MatrixXd::Zero(m, 3);
  for (int j = 0; j < m; ++j) {
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = c.weight.empty() ? 1.0 : c.weight[k];
      a(j, j) += w;
      for (int d = 0; d < 3; ++d) rhs(j, d) += w * c.data[3 * k + d];
    }
  }
  const absl::Span<const double> t = tl.instants();
  Eigen::MatrixXd d2 = Eigen::MatrixXd::Zero(std::max(m - 2, 0), m);
  for (int i = 1; i + 1 < m; ++i) {
    const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i], s = 2 / (h0 + h1);
    d2(i - 1, i - 1) = s / h0;
    d2(i - 1, i) = -s * (1 / h0 + 1 / h1);
    d2(i - 1, i + 1) = s / h1;
  }
  a += alpha * d2.transpose() * d2;
  return a.ldlt().solve(rhs);
}

std::vector<Case> Cases() {
  std::mt19937 rng(17);
  std::vector<Case> cases;
  cases.push_back(MakeCase("uniform", 60, 0, false, false, rng));
  cases.push_back(MakeCase("uniform weighted", 60, 0, true, false, rng));
  cases.push_back(MakeCase("jittered", 60, 0.3, false, false, rng));
  cases.push_back(MakeCase("jittered weighted", 60, 0.3, true, false, rng));
  cases.push_back(MakeCase("repeated times", 60, 0.3, true, true, rng));
  for (int frames : {1, 2, 3, 4}) {
    cases.push_back(MakeCase(absl::StrCat(frames, " frames"), frames, 0.3, false, false, rng));
  }
  return cases;
}

// Row j of W P, summed over instant j's frames.
void WeightedRow(const Case& c, const Timeline& tl, int64_t j, double* b) {
  b[0] = b[1] = b[2] = 0;
  for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
    const double w = c.weight.empty() ? 1.0 : c.weight[k];
    for (int d = 0; d < 3; ++d) b[d] += w * c.data[3 * k + d];
  }
}

TEST(EnergyBandTest, FusedForwardSolveMatchesTheDenseSolve) {
  for (const Case& c : Cases()) {
    const Timeline tl(c.time);
    // alpha / h^4 = 0.01, 10 and 1e4 (h ~ 0.01): the dense reference is accurate to ~1e-12.
    for (double alpha : {1e-10, 1e-7, 1e-4}) {
      std::vector<double> x(3 * tl.size());
      absl::StatusOr<PentadiagonalFactor> f = FactorEnergyBandForward<3>(
          tl, c.weight, alpha, x.data(), 3,
          [&](int64_t j, double* b) { WeightedRow(c, tl, j, b); });
      ASSERT_TRUE(f.ok()) << c.name << ": " << f.status();
      f->BackSubstitute<3>(x.data(), 3, [](int64_t, const double*, double) {});
      const Eigen::MatrixXd want = DenseSolve(c, tl, alpha);
      for (int j = 0; j < tl.size(); ++j) {
        for (int d = 0; d < 3; ++d) {
          EXPECT_NEAR(x[3 * j + d], want(j, d), 1e-9 * (1 + std::abs(want(j, d))))
              << c.name << ", alpha " << alpha << ", instant " << j;
        }
      }
    }
  }
}

TEST(EnergyBandTest, FusedForwardGivesTheTwoPassSolveBitForBit) {
  for (const Case& c : Cases()) {
    const Timeline tl(c.time);
    const int64_t m = tl.size();
    std::vector<double> fused(3 * m), two_pass(3 * m);
    std::vector<double> inverse_fused(m), inverse_two_pass(m);
    absl::StatusOr<PentadiagonalFactor> f = FactorEnergyBandForward<3>(
        tl, c.weight, 1e-7, fused.data(), 3,
        [&](int64_t j, double* b) { WeightedRow(c, tl, j, b); });
    ASSERT_TRUE(f.ok()) << c.name << ": " << f.status();
    f->BackSubstitute<3>(fused.data(), 3,
                         [&](int64_t j, const double*, double z) { inverse_fused[j] = z; });
    absl::StatusOr<PentadiagonalFactor> g = FactorEnergyBand(tl, c.weight, 1e-7);
    ASSERT_TRUE(g.ok()) << c.name << ": " << g.status();
    for (int64_t j = 0; j < m; ++j) WeightedRow(c, tl, j, &two_pass[3 * j]);
    g->Solve<3>(two_pass.data(), 3);
    g->InverseDiagonal(absl::MakeSpan(inverse_two_pass));
    EXPECT_EQ(fused, two_pass) << c.name;
    EXPECT_EQ(inverse_fused, inverse_two_pass) << c.name;
  }
}

TEST(EnergyBandTest, NamesTheRowWhereTheBandIsNotPositiveDefinite) {
  std::mt19937 rng(3);
  const Case c = MakeCase("jittered", 40, 0.3, false, false, rng);
  const Timeline tl(c.time);
  std::vector<double> x(3 * tl.size());
  const absl::StatusOr<PentadiagonalFactor> f = FactorEnergyBandForward<3>(
      tl, c.weight, -1.0, x.data(), 3, [](int64_t, double* b) { b[0] = b[1] = b[2] = 0; });
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), absl::StatusCode::kFailedPrecondition) << f.status();
  EXPECT_NE(f.status().message().find("not positive definite at row "), std::string::npos)
      << f.status();
}

}  // namespace
}  // namespace posefair
