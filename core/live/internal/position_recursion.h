// Eq. (22) over the frames of a live track received so far, factored as its instants arrive:
// the batch optimum of every frame so far, exactly, at any recent instant, in O(depth) a solve.
#ifndef POSEFAIR_CORE_LIVE_INTERNAL_POSITION_RECURSION_H_
#define POSEFAIR_CORE_LIVE_INTERNAL_POSITION_RECURSION_H_

#include <array>
#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "core/numerics/internal/banded.h"

namespace posefair {

// The normal matrix A = W + alpha D2^T D2 of eq. (22) is pentadiagonal, and its LDL^T factor is
// computed row by row in time order. Row j of A is final once instant j + 2 has arrived (energy
// term j + 1 is its last), and a final row's factor depends only on rows before it, so the
// factor of the frames so far is the factor of all earlier final rows (kept) plus two tail rows
// refactored at each arrival. That elimination of the past is the information form of the
// Kalman filter on the state (x_j, x_{j-1}); the back substitution from the newest instant is
// its fixed-lag (RTS) smoother. Both are exact: no instant is held fixed, and the result equals
// a batch solve of every frame so far to rounding.
//
// Open ends (docs/method.md): instants before the first observed one, or after the newest
// observed one, lie on the line through the observed end's two instants, as in the batch. The
// band starts at the first observed instant (earlier instants get no energy term), and while
// the newest instants are missing the solve uses the two rows of the newest observed instant as
// they were when it was the newest (closed_), not the energy-only rows after it.
//
// Class invariant: rows_[j - first_] holds instant j for first_ <= j < size(); the rows before
// dirty_ are factored with their final matrix rows, those from dirty_ on must be refactored.
// closed_ holds instants closed_at_ - 1 and closed_at_ with the terms up to closed_at_ - 1.
//
// Example:
//   PositionRecursion r(alpha);
//   r.AddInstant(t0); r.AddFrame(1.0, p0);  ...
//   std::vector<double> x(3 * (r.size() - k));
//   if (r.Solve(k, absl::MakeSpan(x))) { /* x: instants k, k + 1, ... */ }
class PositionRecursion {
 public:
  // alpha > 0 (a zero weight has no recursion: each instant is its own data).
  explicit PositionRecursion(double alpha) : alpha_(alpha) {}

  // Instant size() at `time`, after every earlier one (strictly later in time).
  void AddInstant(double time);
  // A measurement of the newest instant; weight 0 adds nothing.
  void AddFrame(double weight, const std::array<double, 3>& p);

  // Instants so far, and the oldest still kept.
  int64_t size() const { return first_ + static_cast<int64_t>(rows_.size()); }
  int64_t first() const { return first_; }
  // Instants with data so far.
  int64_t observed() const { return observed_; }

  // The batch optimum of eq. (22) over every frame so far at instants from, from + 1, ..., as
  // many as `out` holds (3 doubles each, at most size() - from). O(size() - from): the back
  // substitution starts at the newest instant. False when there is no unique optimum: fewer
  // than two observed instants (one, if it is the only instant). first() <= from < size().
  bool Solve(int64_t from, absl::Span<double> out);

  // Instants before `from` are no longer solved for and may be dropped (from <= size() - 3:
  // the tail is always kept).
  void Retain(int64_t from);

  // Where the curve heads at `time`: the last solve's two newest estimates extrapolated along
  // their line. False before a solve that reached two instants.
  bool Predict(double time, std::array<double, 3>& out) const;

 private:
  struct Row {
    double time = 0;
    double weight = 0;           // W_j, the instant's total frame weight
    std::array<double, 3> b{};   // sum of w p over its frames
    BandRow a;                   // A's entries so far (final for rows before size() - 2)
    BandRow factor;              // 1/D_j, L(j,j-1), L(j,j-2)
    std::array<double, 3> z{};   // L^-1 b
  };
  Row& At(int64_t j) { return rows_[static_cast<size_t>(j - first_)]; }
  const Row& At(int64_t j) const { return rows_[static_cast<size_t>(j - first_)]; }
  // Row j of the band, or null before its start (first_, first_observed_).
  const Row* Band(int64_t j) const;
  // Refactors rows dirty_..size()-1; false if a pivot is not positive.
  bool Refactor();
  // Factors closed_ (once per closed_at_); false if a pivot is not positive.
  bool FactorClosed();
  // Back-substitutes from instant `top` down, rows top - 1 and top from `top_rows`, writing
  // instants [from, end) at or above the band's start into out; keeps top - 1 and top for
  // Predict, and puts the lowest two instants reached in start_x (the band's first two when
  // `from` is before it: the leading open end).
  void BackSubstitute(int64_t top, const Row* top_rows, int64_t from, int64_t end,
                      absl::Span<double> out, double start_x[2][3]);

  double alpha_;
  // The last solve's two newest instants: times and estimates, older first.
  int newest_count_ = 0;
  double newest_time_[2] = {0, 0};
  double newest_x_[2][3] = {};
  int64_t first_ = 0;
  int64_t observed_ = 0;
  int64_t first_observed_ = -1;  // -1 before the first observed instant
  int64_t last_observed_ = -1;
  int64_t closed_at_ = -1;
  bool closed_factored_ = false;
  Row closed_[2];
  int64_t dirty_ = 0;
  std::vector<Row> rows_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_INTERNAL_POSITION_RECURSION_H_
