// LDL^T factorisations of the SPD band systems behind eq. (22) and (23): scalar pentadiagonal
// (positions, one factor for x, y, z) and 3x3-block pentadiagonal (orientation normal equations).
#ifndef POSEFAIR_CORE_NUMERICS_INTERNAL_BANDED_H_
#define POSEFAIR_CORE_NUMERICS_INTERNAL_BANDED_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/numerics/internal/large_buffer.h"
#include "core/numerics/quaternion.h"

namespace posefair {

// Row j of a symmetric pentadiagonal matrix A: diag = A(j,j), sub1 = A(j,j-1), sub2 = A(j,j-2).
// After factorisation the same slots hold 1/D_j, L(j,j-1) and L(j,j-2).
struct BandRow {
  double diag = 0;
  double sub1 = 0;
  double sub2 = 0;
};

// Rows of a band, one per instant, in huge pages when long (large_buffer.h).
using BandRows = std::vector<BandRow, HugePageAllocator<BandRow>>;

// Factors row j in place (into 1/D_j, L(j,j-1), L(j,j-2)) given the already factored rows j-1
// and j-2 (null where they do not exist) and returns the pivot D_j, not inverted, so a caller
// can test it. Row-at-a-time so that a live track can factor rows as its instants arrive.
inline double FactorBandRow(BandRow& r, const BandRow* prev1, const BandRow* prev2) {
  // A(j,j-2) = L(j,j-2) D_{j-2}, so L(j,j-1) D_{j-1} = A(j,j-1) - A(j,j-2) L(j-1,j-2).
  const double f = r.sub2;
  double g = r.sub1;
  double d = r.diag;
  if (prev2 != nullptr) {
    r.sub2 = f * prev2->diag;
    g -= f * prev1->sub1;
    d -= r.sub2 * f;
  } else {
    r.sub2 = 0;
  }
  if (prev1 != nullptr) {
    r.sub1 = g * prev1->diag;
    d -= r.sub1 * g;
  } else {
    r.sub1 = 0;
  }
  r.diag = 1.0 / d;
  return d;
}

// Forward substitution L Y = B for K right-hand sides, one factored row at a time, in order:
// y_j = b_j - L(j,j-1) y_{j-1} - L(j,j-2) y_{j-2}. The pass is bound by the latency of the row
// just computed, so the previous two rows are carried here (in registers, once inlined) rather
// than re-read right after their store (a store-forwarding delay on the chain), and only one
// multiply and one subtract depend on them. Row 0 has zero sub1/sub2 and row 1 zero sub2
// (FactorBandRow), so the same formula serves every row.
template <int K>
struct ForwardSubstitution {
  double p1[K] = {};  // y_{j-1}
  double p2[K] = {};  // y_{j-2}

  // b_j -> y_j in place, given factored row j.
  void Row(const BandRow& r, double* y) {
    for (int k = 0; k < K; ++k) {
      const double v = (y[k] - r.sub2 * p2[k]) - r.sub1 * p1[k];
      y[k] = v;
      p2[k] = p1[k];
      p1[k] = v;
    }
  }
};

// A = L D L^T for a pentadiagonal SPD matrix, stored as a head of explicit rows, an optional
// steady row repeated through the middle, and a tail. The steady row is what makes the
// uniform case cheap: for a Toeplitz interior the factor rows converge geometrically to a fixed
// point, so once they stop changing (to a few ulps) the rest of the interior needs no work.
class PentadiagonalFactor {
 public:
  // Factors rows in place (general case: every row stored). Fails with FailedPrecondition
  // naming the row if a pivot is not positive, i.e. A is not SPD.
  static absl::StatusOr<PentadiagonalFactor> Factor(BandRows rows);

  // Wraps rows already factored by FactorBandRow in order (a caller that assembles and factors in
  // one pass), and the error Factor gives for a pivot d at row j that is not positive.
  static PentadiagonalFactor FromFactoredRows(BandRows rows);
  static absl::Status NotPositiveDefinite(int64_t row, double pivot);

  // Factors weight * I + kappa * D2^T D2 of size m, D2 the (m-2) x m second-difference matrix
  // with stencil (1, -2, 1): the uniform-step, uniform-weight position system of eq. (22) with
  // kappa = alpha / h^4. O(rows until convergence) work and memory, not O(m).
  // `storage` lends its capacity to the stored rows (see ReleaseStorage).
  static PentadiagonalFactor FactorUniform(int64_t m, double weight, double kappa,
                                           BandRows storage = {});

  // The stored rows' memory, emptied, for the next factor of the same size to reuse: a search
  // that factors dozens of trial weights of a long track then faults its pages in once.
  BandRows ReleaseStorage() && {
    head_.clear();
    return std::move(head_);
  }

  int64_t size() const { return size_; }
  // Rows that are stored explicitly (the rest repeat the steady row).
  int64_t stored_rows() const { return static_cast<int64_t>(head_.size() + tail_.size()); }

  // Solves A X = B in place for K right-hand sides stored row-major with row stride `stride`
  // (e.g. x, y, z of one frame side by side).
  template <int K>
  void Solve(double* b, int64_t stride) const {
    SolveRows<K>(b, stride, [](int64_t, double*) {}, [](int64_t, const double*, double) {});
  }

  // The diagonal of A^-1 (size() entries) in O(m) without forming the inverse: Takahashi's
  // selected inversion, Z = D^-1 L^-1 + (I - L^T) Z, which for a band of width 2 needs only
  // Z's entries inside the band. The trace of the smoother's hat matrix is built from it.
  void InverseDiagonal(absl::Span<double> out) const {
    SolveRows<0>(nullptr, 0, [](int64_t, double*) {},
                 [out](int64_t j, const double*, double z) { out[j] = z; });
  }

  // Solve<K> and InverseDiagonal in the same two passes, for a caller that needs both and would
  // otherwise stream the band and the right-hand side four times: the forward pass first calls
  // rhs(j, b_j) to write row j of B (K values at b + j * stride), the backward pass calls
  // on_row(j, x_j, Z(j,j)) once row j of X = A^-1 B is final, last row first.
  template <int K, typename Rhs, typename OnRow>
  void SolveRows(double* b, int64_t stride, Rhs rhs, OnRow on_row) const;

  // SolveRows' two passes apart: the forward one (L Y = B in place, rhs(j, b_j) writing row j of
  // B first), and the backward one (X = L^-T D^-1 Y in place, on_row(j, x_j, Z(j,j)) last row
  // first; on_row may overwrite x_j, as the pass carries the rows it still needs itself).
  // FactorEnergyBandForward runs the forward pass while it factors. BackSubstitute returns
  // on_row as the pass left it (as std::for_each does), so that sums a functor keeps in its own
  // members can stay in registers: a lambda adding into the caller's variables through
  // references must store them at every row, since x's stores might alias them.
  template <int K, typename Rhs>
  void ForwardSubstitute(double* b, int64_t stride, Rhs rhs) const;
  template <int K, typename OnRow>
  OnRow BackSubstitute(double* b, int64_t stride, OnRow on_row) const;

 private:
  const BandRow& Row(int64_t j) const {
    if (j < static_cast<int64_t>(head_.size())) return head_[j];
    const int64_t tail_begin = size_ - static_cast<int64_t>(tail_.size());
    if (j >= tail_begin) return tail_[j - tail_begin];
    return steady_;
  }

  int64_t size_ = 0;
  BandRows head_;
  BandRow steady_;
  BandRows tail_;
};

// Row j of a symmetric block-pentadiagonal matrix with 3x3 blocks; after factorisation the
// slots hold D_j^-1, L(j,j-1) and L(j,j-2). Left uninitialised by default on purpose: solvers
// allocate a million of these and write each before reading it, and zero-filling 216 MB cost
// more than a Gauss-Newton iteration. Use Zero() where a cleared row is meant.
struct BlockBandRow {
  Mat3 diag;
  Mat3 sub1;
  Mat3 sub2;

  static BlockBandRow Zero() { return {Mat3::Zero(), Mat3::Zero(), Mat3::Zero()}; }
};

// Factors row j in place given the already factored rows j-1 and j-2 (null where they do not
// exist). Returns false if the pivot block is not SPD. Row-at-a-time so that a caller can factor
// while it assembles (orientation_fairing streams rows straight from the objective).
bool FactorBlockRow(BlockBandRow& row, const BlockBandRow* prev1, const BlockBandRow* prev2);

// A factored BlockBandRow as a long solve stores it: D_j^-1 is symmetric (FactorBlockRow makes
// it so exactly), so its six distinct entries are kept, 192 bytes an instant instead of 216.
struct PackedBlockRow {
  double inverse_pivot[6];  // D_j^-1 (0,0), (1,1), (2,2), (0,1), (0,2), (1,2)
  Mat3 sub1;
  Mat3 sub2;

  static PackedBlockRow Pack(const BlockBandRow& r) {
    const Mat3& d = r.diag;
    return {{d(0, 0), d(1, 1), d(2, 2), d(0, 1), d(0, 2), d(1, 2)}, r.sub1, r.sub2};
  }
  Mat3 InversePivot() const {
    const double* p = inverse_pivot;
    Mat3 d;
    d << p[0], p[3], p[4], p[3], p[1], p[5], p[4], p[5], p[2];
    return d;
  }
};

inline const Mat3& InversePivotOf(const BlockBandRow& row) { return row.diag; }
inline Mat3 InversePivotOf(const PackedBlockRow& row) { return row.InversePivot(); }

// Forward substitution for one row: y_j -= L(j,j-1) y_{j-1} + L(j,j-2) y_{j-2}.
template <typename Row>
void ForwardSubstituteBlockRow(const Row& row, double* y_j, const double* y_1, const double* y_2) {
  Eigen::Map<Vec3> y(y_j);
  if (y_1 != nullptr) y.noalias() -= row.sub1 * Eigen::Map<const Vec3>(y_1);
  if (y_2 != nullptr) y.noalias() -= row.sub2 * Eigen::Map<const Vec3>(y_2);
}

// The rest of the solve after forward substitution: x = L^-T D^-1 y, in place, last row first.
// Calls on_row(j) once x_j is final, so a caller can use it in the same pass. Row is
// BlockBandRow or PackedBlockRow.
template <typename Row, typename OnRow>
void BackSubstituteBlock(absl::Span<const Row> factor, absl::Span<double> y, OnRow on_row) {
  const int64_t m = static_cast<int64_t>(factor.size());
  using Map3 = Eigen::Map<Vec3>;
  for (int64_t j = m - 1; j >= 0; --j) {
    Map3 x(y.data() + 3 * j);
    Vec3 z = InversePivotOf(factor[j]) * x;
    if (j + 1 < m) z.noalias() -= factor[j + 1].sub1.transpose() * Map3(y.data() + 3 * (j + 1));
    if (j + 2 < m) z.noalias() -= factor[j + 2].sub2.transpose() * Map3(y.data() + 3 * (j + 2));
    x = z;
    on_row(j);
  }
}

template <int K, typename Rhs, typename OnRow>
void PentadiagonalFactor::SolveRows(double* b, int64_t stride, Rhs rhs, OnRow on_row) const {
  ForwardSubstitute<K>(b, stride, rhs);
  BackSubstitute<K>(b, stride, on_row);
}

template <int K, typename Rhs>
void PentadiagonalFactor::ForwardSubstitute(double* b, int64_t stride, Rhs rhs) const {
  if constexpr (K > 0) {
    ForwardSubstitution<K> forward;
    for (int64_t j = 0; j < size_; ++j) {
      double* y = b + j * stride;
      rhs(j, y);
      forward.Row(Row(j), y);
    }
  }
}

template <int K, typename OnRow>
OnRow PentadiagonalFactor::BackSubstitute(double* b, int64_t stride, OnRow on_row) const {
  const int64_t m = size_;
  // Carries the rows just computed in registers, as ForwardSubstitution does.
  // L^T x = D^-1 y, last row first: x_j = y_j / D_j - L(j+1,j) x_{j+1} - L(j+2,j) x_{j+2}.
  // Z = A^-1 inside the band obeys the same recurrence with the unit vector for y (Takahashi):
  // Z(j,k) = [j == k] / D_j - L(j+1,j) Z(j+1,k) - L(j+2,j) Z(j+2,k) for k >= j.
  double n1[K > 0 ? K : 1] = {}, n2[K > 0 ? K : 1] = {};
  double l1 = 0, l2 = 0;             // L(j+1,j) and L(j+2,j)
  double next_sub2 = 0;              // L(j+1,j-1), which becomes l2 one row up
  double z11 = 0, z12 = 0, z22 = 0;  // Z(j+1,j+1), Z(j+1,j+2), Z(j+2,j+2)
  for (int64_t j = m - 1; j >= 0; --j) {
    const BandRow& r = Row(j);
    double* x = K > 0 ? b + j * stride : nullptr;
    for (int k = 0; k < K; ++k) {
      const double v = (x[k] * r.diag - l2 * n2[k]) - l1 * n1[k];
      x[k] = v;
      n2[k] = n1[k];
      n1[k] = v;
    }
    const double z01 = -(l1 * z11 + l2 * z12);
    const double z02 = -(l1 * z12 + l2 * z22);
    const double z00 = r.diag - (l1 * z01 + l2 * z02);
    on_row(j, x, z00);
    z22 = z11;
    z12 = z01;
    z11 = z00;
    l2 = next_sub2;
    next_sub2 = r.sub2;
    l1 = r.sub1;
  }
  return on_row;
}

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_BANDED_H_
