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

absl::StatusOr<PentadiagonalFactor> PentadiagonalFactor::Factor(BandRows rows) {
  for (int64_t j = 0; j < static_cast<int64_t>(rows.size()); ++j) {
    const double d =
        FactorBandRow(rows[j], j >= 1 ? &rows[j - 1] : nullptr, j >= 2 ? &rows[j - 2] : nullptr);
    if (!(d > 0) || !std::isfinite(d)) return NotPositiveDefinite(j, d);
  }
  return FromFactoredRows(std::move(rows));
}

PentadiagonalFactor PentadiagonalFactor::FromFactoredRows(BandRows rows) {
  PentadiagonalFactor f;
  f.size_ = static_cast<int64_t>(rows.size());
  f.head_ = std::move(rows);
  return f;
}

absl::Status PentadiagonalFactor::NotPositiveDefinite(int64_t row, double pivot) {
  return absl::FailedPreconditionError(absl::StrCat(
      "band system is not positive definite at row ", row, " (pivot ", pivot, ")"));
}

PentadiagonalFactor PentadiagonalFactor::FactorUniform(int64_t m, double weight, double kappa,
                                                       BandRows storage) {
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
  f.head_ = std::move(storage);
  f.head_.clear();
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
