// Band LDL^T against dense Eigen solves, the uniform (steady-row) factor against the general
// one, and the refusal of matrices that are not positive definite.
#include "core/numerics/internal/banded.h"

#include <random>

#include "Eigen/Dense"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace posefair {
namespace {

// The whole-matrix block LDL^T and solve, from the row-at-a-time primitives the solvers use.
absl::Status FactorBlockPentadiagonal(absl::Span<BlockBandRow> rows) {
  const int64_t m = static_cast<int64_t>(rows.size());
  for (int64_t j = 0; j < m; ++j) {
    if (!FactorBlockRow(rows[j], j >= 1 ? &rows[j - 1] : nullptr,
                        j >= 2 ? &rows[j - 2] : nullptr)) {
      return absl::FailedPreconditionError(
          absl::StrCat("block band system is not positive definite at row ", j));
    }
  }
  return absl::OkStatus();
}

void SolveBlockPentadiagonal(absl::Span<const BlockBandRow> factor, absl::Span<double> b) {
  const int64_t m = static_cast<int64_t>(factor.size());
  for (int64_t j = 0; j < m; ++j) {
    ForwardSubstituteBlockRow(factor[j], &b[3 * j], j >= 1 ? &b[3 * (j - 1)] : nullptr,
                              j >= 2 ? &b[3 * (j - 2)] : nullptr);
  }
  BackSubstituteBlock(factor, b, [](int64_t) {});
}


// The band rows of a dense symmetric block-pentadiagonal matrix.
std::vector<BlockBandRow> BlockRows(const Eigen::MatrixXd& a) {
  const int m = static_cast<int>(a.rows() / 3);
  std::vector<BlockBandRow> rows(m, BlockBandRow::Zero());
  for (int r = 0; r < m; ++r) {
    rows[r].diag = a.block<3, 3>(3 * r, 3 * r);
    if (r >= 1) rows[r].sub1 = a.block<3, 3>(3 * r, 3 * (r - 1));
    if (r >= 2) rows[r].sub2 = a.block<3, 3>(3 * r, 3 * (r - 2));
  }
  return rows;
}

// A random SPD pentadiagonal matrix: B^T B + I for a random banded B.
Eigen::MatrixXd RandomPentadiagonal(int m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(m, m);
  for (int i = 0; i < m; ++i) {
    for (int j = i; j < std::min(m, i + 2); ++j) b(i, j) = u(rng);
  }
  return b.transpose() * b + Eigen::MatrixXd::Identity(m, m);
}

// The band rows of a dense symmetric pentadiagonal matrix.
BandRows Rows(const Eigen::MatrixXd& a) {
  BandRows rows(a.rows());
  for (int j = 0; j < a.rows(); ++j) {
    rows[j].diag = a(j, j);
    if (j >= 1) rows[j].sub1 = a(j, j - 1);
    if (j >= 2) rows[j].sub2 = a(j, j - 2);
  }
  return rows;
}

TEST(BandedTest, PentadiagonalSolveMatchesDense) {
  std::mt19937 rng(5);
  for (int m : {1, 2, 3, 4, 7, 40}) {
    const Eigen::MatrixXd a = RandomPentadiagonal(m, rng);
    absl::StatusOr<PentadiagonalFactor> f = PentadiagonalFactor::Factor(Rows(a));
    ASSERT_TRUE(f.ok()) << f.status();
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Random(m, 3);
    Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> x = rhs;
    f->Solve<3>(x.data(), 3);
    const Eigen::MatrixXd expected = a.ldlt().solve(rhs);
    EXPECT_LE((x - expected).norm(), 1e-12 * expected.norm()) << "m = " << m;
  }
}

// W + kappa D2^T D2 with random positive (or zero) weights: the shape of eq. (22)'s matrix.
Eigen::MatrixXd RandomEnergyMatrix(int m, double kappa, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 2);
  Eigen::MatrixXd d2 = Eigen::MatrixXd::Zero(std::max(0, m - 2), m);
  for (int i = 0; i + 2 < m; ++i) d2.row(i).segment(i, 3) << 1, -2, 1;
  Eigen::MatrixXd a = kappa * d2.transpose() * d2;
  for (int j = 0; j < m; ++j) a(j, j) += (j % 5 == 3) ? 0.0 : u(rng) + 0.1;
  return a;
}

TEST(BandedTest, InverseDiagonalMatchesTheDenseInverse) {
  std::mt19937 rng(11);
  for (int m : {1, 2, 3, 4, 9, 60}) {
    for (double kappa : {0.0, 0.5, 300.0}) {
      if (kappa == 0 && m >= 4) continue;  // the zero-weight row makes it singular
      const Eigen::MatrixXd a = RandomEnergyMatrix(m, kappa, rng);
      absl::StatusOr<PentadiagonalFactor> f = PentadiagonalFactor::Factor(Rows(a));
      ASSERT_TRUE(f.ok()) << f.status();
      std::vector<double> diag(m);
      f->InverseDiagonal(absl::MakeSpan(diag));
      const Eigen::MatrixXd inv = a.inverse();
      for (int j = 0; j < m; ++j) {
        EXPECT_NEAR(diag[j], inv(j, j), 1e-10 * std::abs(inv(j, j))) << m << " " << kappa << " " << j;
      }
    }
  }
  // The uniform factor repeats a steady row through the middle; its inverse diagonal must still
  // be the dense one's (ends and interior).
  const int m = 400;
  const double kappa = 50;
  Eigen::MatrixXd d2 = Eigen::MatrixXd::Zero(m - 2, m);
  for (int i = 0; i + 2 < m; ++i) d2.row(i).segment(i, 3) << 1, -2, 1;
  const Eigen::MatrixXd a = Eigen::MatrixXd::Identity(m, m) + kappa * d2.transpose() * d2;
  const PentadiagonalFactor f = PentadiagonalFactor::FactorUniform(m, 1.0, kappa);
  ASSERT_LT(f.stored_rows(), m);
  std::vector<double> diag(m);
  f.InverseDiagonal(absl::MakeSpan(diag));
  const Eigen::MatrixXd inv = a.inverse();
  for (int j = 0; j < m; ++j) EXPECT_NEAR(diag[j], inv(j, j), 1e-9) << j;
}

TEST(BandedTest, UniformFactorAgreesWithGeneralAndStoresFewRows) {
  for (double kappa : {1.0, 1e3, 1e6}) {
    const int m = 20000;
    BandRows rows(m);
    for (int i = 1; i + 1 < m; ++i) {
      const double s[3] = {1, -2, 1};
      rows[i - 1].diag += kappa * s[0] * s[0];
      rows[i].diag += kappa * s[1] * s[1];
      rows[i + 1].diag += kappa * s[2] * s[2];
      rows[i].sub1 += kappa * s[0] * s[1];
      rows[i + 1].sub1 += kappa * s[1] * s[2];
      rows[i + 1].sub2 += kappa * s[0] * s[2];
    }
    for (auto& r : rows) r.diag += 1;
    absl::StatusOr<PentadiagonalFactor> general = PentadiagonalFactor::Factor(rows);
    ASSERT_TRUE(general.ok());
    const PentadiagonalFactor uniform = PentadiagonalFactor::FactorUniform(m, 1.0, kappa);
    EXPECT_LT(uniform.stored_rows(), 5000) << kappa;
    // Both must solve the system to working precision (backward error ~ eps |A| |x|).
    std::mt19937 rng(6);
    std::normal_distribution<double> g(0, 1);
    std::vector<double> b(m);
    for (int j = 0; j < m; ++j) b[j] = std::sin(0.01 * j) + 0.1 * g(rng);
    for (const PentadiagonalFactor* f : std::vector<const PentadiagonalFactor*>{&*general, &uniform}) {
      std::vector<double> x = b;
      f->Solve<1>(x.data(), 1);
      double residual = 0, scale = 0;
      for (int j = 0; j < m; ++j) {
        double ax = rows[j].diag * x[j];
        if (j >= 1) ax += rows[j].sub1 * x[j - 1];
        if (j >= 2) ax += rows[j].sub2 * x[j - 2];
        if (j + 1 < m) ax += rows[j + 1].sub1 * x[j + 1];
        if (j + 2 < m) ax += rows[j + 2].sub2 * x[j + 2];
        residual = std::max(residual, std::abs(ax - b[j]));
        scale = std::max(scale, std::abs(x[j]));
      }
      EXPECT_LE(residual, 1e-14 * (1 + 16 * kappa) * scale) << "kappa " << kappa;
    }
  }
}

TEST(BandedTest, UniformFactorOfShortSystems) {
  for (int m = 1; m < 12; ++m) {
    const PentadiagonalFactor f = PentadiagonalFactor::FactorUniform(m, 1.0, 10.0);
    Eigen::MatrixXd a = Eigen::MatrixXd::Identity(m, m);
    for (int i = 1; i + 1 < m; ++i) {
      Eigen::VectorXd r = Eigen::VectorXd::Zero(m);
      r(i - 1) = 1;
      r(i) = -2;
      r(i + 1) = 1;
      a += 10.0 * r * r.transpose();
    }
    Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(m, -1, 2);
    Eigen::VectorXd x = b;
    f.Solve<1>(x.data(), 1);
    EXPECT_LE((a * x - b).norm(), 1e-12) << m;
  }
}

TEST(BandedTest, RefusesIndefiniteMatrices) {
  BandRows rows = {{1, 0, 0}, {1, 2, 0}, {1, 0, 0}};
  absl::StatusOr<PentadiagonalFactor> f = PentadiagonalFactor::Factor(rows);
  EXPECT_EQ(f.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(f.status().message().find("row 1"), std::string::npos);
}

TEST(BandedTest, BlockSolveMatchesDense) {
  std::mt19937 rng(7);
  for (int m : {1, 2, 3, 10}) {
    const int n = 3 * m;
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, n);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < n; ++i) {
      for (int j = i; j < std::min(n, 3 * (i / 3 + 2) + 3); ++j) b(i, j) = u(rng);
    }
    Eigen::MatrixXd a = b.transpose() * b + 0.1 * Eigen::MatrixXd::Identity(n, n);
    // Keep it block pentadiagonal: zero blocks more than two apart.
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) {
        if (std::abs(i - j) > 2) a.block<3, 3>(3 * i, 3 * j).setZero();
      }
    }
    a += n * Eigen::MatrixXd::Identity(n, n);  // stays SPD after the zeroing
    std::vector<BlockBandRow> rows = BlockRows(a);
    ASSERT_TRUE(FactorBlockPentadiagonal(absl::MakeSpan(rows)).ok());
    Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
    Eigen::VectorXd x = rhs;
    SolveBlockPentadiagonal(rows, absl::MakeSpan(x.data(), n));
    EXPECT_LE((a * x - rhs).norm(), 1e-12 * rhs.norm()) << m;
  }
}

// The orientation normal matrix: a strong second-difference stencil whose blocks are near, but
// not exactly, multiples of I. Rounding asymmetry in the pivots grows ~4x per row here unless
// it is projected out; 200 rows would lose every digit.
TEST(BandedTest, BlockSolveStaysAccurateOnStiffNearlyIsotropicSystems) {
  std::srand(8);
  const int m = 200, n = 3 * m;
  const double kappa = 1e3;
  Eigen::MatrixXd a = 2 * Eigen::MatrixXd::Identity(n, n);
  for (int i = 1; i + 1 < m; ++i) {
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(3, n);
    j.block<3, 3>(0, 3 * i - 3) = Mat3::Identity() + 0.01 * Mat3::Random();
    j.block<3, 3>(0, 3 * i) = -2 * Mat3::Identity() + 0.01 * Mat3::Random();
    j.block<3, 3>(0, 3 * i + 3) = Mat3::Identity() + 0.01 * Mat3::Random();
    a += kappa * j.transpose() * j;
  }
  std::vector<BlockBandRow> rows = BlockRows(a);
  ASSERT_TRUE(FactorBlockPentadiagonal(absl::MakeSpan(rows)).ok());
  Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
  Eigen::VectorXd x = rhs;
  SolveBlockPentadiagonal(rows, absl::MakeSpan(x.data(), n));
  EXPECT_LE((a * x - rhs).norm(), 1e-11 * rhs.norm());
}

TEST(BandedTest, BlockFactorRefusesIndefinitePivots) {
  std::vector<BlockBandRow> rows(2, BlockBandRow::Zero());
  rows[0].diag = Mat3::Identity();
  rows[1].diag = -Mat3::Identity();
  const absl::Status s = FactorBlockPentadiagonal(absl::MakeSpan(rows));
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace posefair
