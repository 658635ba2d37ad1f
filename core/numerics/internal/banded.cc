// Band LDL^T: O(m) factor and solve; the uniform case stops factoring once rows converge.
#include "core/numerics/internal/banded.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace posefair {
namespace {

bool Settled(double a, double b) {
  return std::abs(a - b) <= 4 * std::numeric_limits<double>::epsilon() * std::abs(a);
}

}  // namespace

absl::StatusOr<PentadiagonalFactor> PentadiagonalFactor::Factor(std::vector<BandRow> rows) {
  for (int64_t j = 0; j < static_cast<int64_t>(rows.size()); ++j) {
    const double d =
        FactorBandRow(rows[j], j >= 1 ? &rows[j - 1] : nullptr, j >= 2 ? &rows[j - 2] : nullptr);
    if (!(d > 0) || !std::isfinite(d)) return NotPositiveDefinite(j, d);
  }
  return FromFactoredRows(std::move(rows));
}

PentadiagonalFactor PentadiagonalFactor::FromFactoredRows(std::vector<BandRow> rows) {
  PentadiagonalFactor f;
  f.size_ = static_cast<int64_t>(rows.size());
  f.head_ = std::move(rows);
  return f;
}

absl::Status PentadiagonalFactor::NotPositiveDefinite(int64_t row, double pivot) {
  return absl::FailedPreconditionError(absl::StrCat(
      "band system is not positive definite at row ", row, " (pivot ", pivot, ")"));
}

PentadiagonalFactor PentadiagonalFactor::FactorUniform(int64_t m, double weight, double kappa) {
  // Matrix row j of weight*I + kappa*D2^T D2, where energy rows run over 1..m-2 and have the
  // stencil (1, -2, 1) on columns (i-1, i, i+1).
  auto matrix_row = [m, weight, kappa](int64_t j) {
    auto has = [m](int64_t i) { return i >= 1 && i <= m - 2; };
    BandRow r;
    r.diag = weight + kappa * ((has(j + 1) ? 1 : 0) + (has(j) ? 4 : 0) + (has(j - 1) ? 1 : 0));
    r.sub1 = j >= 1 ? kappa * ((has(j) ? -2 : 0) + (has(j - 1) ? -2 : 0)) : 0;
    r.sub2 = j >= 2 ? kappa * (has(j - 1) ? 1 : 0) : 0;
    return r;
  };
  PentadiagonalFactor f;
  f.size_ = m;
  // Rows 2..m-3 are identical in A; the last two differ, so they are factored explicitly.
  const int64_t interior_end = m - 2;
  int64_t j = 0;
  for (; j < m; ++j) {
    if (j >= 5 && j < interior_end) {
      const BandRow& a = f.head_[j - 1];
      const BandRow& b = f.head_[j - 2];
      const BandRow& c = f.head_[j - 3];
      if (Settled(a.diag, b.diag) && Settled(a.sub1, b.sub1) && Settled(a.sub2, b.sub2) &&
          Settled(b.diag, c.diag) && Settled(b.sub1, c.sub1) && Settled(b.sub2, c.sub2)) {
        break;
      }
    }
    BandRow r = matrix_row(j);
    const int64_t n = static_cast<int64_t>(f.head_.size());
    FactorBandRow(r, n >= 1 ? &f.head_[n - 1] : nullptr, n >= 2 ? &f.head_[n - 2] : nullptr);
    f.head_.push_back(r);
  }
  if (j < m) {
    // Converged before the tail: the steady row stands for rows head_.size() .. m-3.
    f.steady_ = f.head_.back();
    for (int64_t t = interior_end; t < m; ++t) {
      BandRow r = matrix_row(t);
      const BandRow* p1 = t - 1 >= interior_end ? &f.tail_.back() : &f.steady_;
      const BandRow* p2 = t - 2 >= interior_end ? &f.tail_[f.tail_.size() - 2] : &f.steady_;
      FactorBandRow(r, p1, p2);
      f.tail_.push_back(r);
    }
  }
  return f;
}

template <int K>
void PentadiagonalFactor::Solve(double* b, int64_t stride) const {
  const int64_t m = size_;
  // Both passes are bound by the latency of the row just computed, so the previous two rows are
  // carried in registers (re-reading them right after the store would add a store-forwarding
  // delay to the chain) and only one multiply and one subtract depend on them. Row 0 has zero
  // sub1/sub2 and row 1 zero sub2 (FactorBandRow), so the same formula serves every row.
  double p1[K] = {}, p2[K] = {};
  for (int64_t j = 0; j < m; ++j) {
    const BandRow& r = Row(j);
    double* y = b + j * stride;
    for (int k = 0; k < K; ++k) {
      const double v = (y[k] - r.sub2 * p2[k]) - r.sub1 * p1[k];
      y[k] = v;
      p2[k] = p1[k];
      p1[k] = v;
    }
  }
  // L^T x = D^-1 y, last row first: x_j = y_j / D_j - L(j+1,j) x_{j+1} - L(j+2,j) x_{j+2}.
  double n1[K] = {}, n2[K] = {};
  double l1 = 0, l2 = 0;  // L(j+1,j) and L(j+2,j)
  double next_sub2 = 0;   // L(j+1,j-1), which becomes l2 one row up
  for (int64_t j = m - 1; j >= 0; --j) {
    const BandRow& r = Row(j);
    double* x = b + j * stride;
    for (int k = 0; k < K; ++k) {
      const double v = (x[k] * r.diag - l2 * n2[k]) - l1 * n1[k];
      x[k] = v;
      n2[k] = n1[k];
      n1[k] = v;
    }
    l2 = next_sub2;
    next_sub2 = r.sub2;
    l1 = r.sub1;
  }
}

template void PentadiagonalFactor::Solve<1>(double*, int64_t) const;
template void PentadiagonalFactor::Solve<3>(double*, int64_t) const;

void PentadiagonalFactor::InverseDiagonal(absl::Span<double> out) const {
  // From the last row up, Z(j,k) = [j == k] / D_j - L(j+1,j) Z(j+1,k) - L(j+2,j) Z(j+2,k) for
  // k >= j; rows j+1 and j+2 of Z inside the band are the whole state.
  double z11 = 0, z12 = 0, z22 = 0;  // Z(j+1,j+1), Z(j+1,j+2), Z(j+2,j+2)
  for (int64_t j = size_ - 1; j >= 0; --j) {
    const double l1 = j + 1 < size_ ? Row(j + 1).sub1 : 0;
    const double l2 = j + 2 < size_ ? Row(j + 2).sub2 : 0;
    const double z01 = -(l1 * z11 + l2 * z12);
    const double z02 = -(l1 * z12 + l2 * z22);
    const double z00 = Row(j).diag - (l1 * z01 + l2 * z02);
    out[j] = z00;
    z22 = z11;
    z12 = z01;
    z11 = z00;
  }
}

bool FactorBlockRow(BlockBandRow& r, const BlockBandRow* prev1, const BlockBandRow* prev2) {
  // Same recurrence as FactorBandRow, with 3x3 blocks: A(j,j-2) = L(j,j-2) D_{j-2} gives
  // L(j,j-1) D_{j-1} = A(j,j-1) - A(j,j-2) L(j-1,j-2)^T and
  // D_j = A(j,j) - L(j,j-1) (L(j,j-1) D_{j-1})^T - L(j,j-2) A(j,j-2)^T.
  const Mat3 f = r.sub2;
  Mat3 g = r.sub1;
  Mat3 d = r.diag;
  if (prev2 != nullptr) {
    r.sub2 = f.lazyProduct(prev2->diag);
    g.noalias() -= f.lazyProduct(prev1->sub1.transpose());
    d.noalias() -= r.sub2.lazyProduct(f.transpose());
  } else {
    r.sub2.setZero();
  }
  if (prev1 != nullptr) {
    r.sub1 = g.lazyProduct(prev1->diag);
    d.noalias() -= r.sub1.lazyProduct(g.transpose());
  } else {
    r.sub1.setZero();
  }
  // In exact arithmetic d is symmetric; rounding leaves an antisymmetric part that this
  // recurrence amplifies (by about |L(j,j-1)|^2 per row, ~4 for smooth problems), so it is
  // projected out before inverting. Without this, 50 rows can lose all accuracy.
  d = 0.5 * (d + d.transpose()).eval();
  // The pivot block is SPD iff its leading minors are positive.
  const double m1 = d(0, 0);
  const double m2 = d(0, 0) * d(1, 1) - d(0, 1) * d(1, 0);
  const double det = d.determinant();
  if (!(m1 > 0 && m2 > 0 && det > 0) || !std::isfinite(det)) return false;
  const Mat3 inv = d.inverse();
  r.diag = 0.5 * (inv + inv.transpose());
  return true;
}

}  // namespace posefair
