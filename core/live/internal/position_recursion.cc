// Rows enter as instants and frames arrive; Solve refactors the rows that changed (the tail)
// and back-substitutes from the newest instant down to the one asked for.
#include "core/live/internal/position_recursion.h"

#include <algorithm>
#include <cmath>

#include "core/numerics/internal/energy_band.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {
namespace {

// The rows kept behind the oldest one solved for: the next arrival refactors from size() - 3,
// whose factor needs the two rows before it.
constexpr int64_t kKeptRows = 4;

}  // namespace

void PositionRecursion::AddInstant(double time) {
  const int64_t n = size();
  if (n - 1 >= first_ && At(n - 1).weight > 0) {
    // Instant n - 1 closes observed: its rows before term n - 1 are those of its open end.
    closed_at_ = n - 1;
    closed_[0] = n - 2 >= first_ ? At(n - 2) : Row{};
    closed_[1] = At(n - 1);
    closed_factored_ = false;
  }
  rows_.push_back(Row{});
  rows_.back().time = time;
  if (n - 2 >= first_ && first_observed_ >= 0 && n - 2 >= first_observed_) {
    const SecondDifference s =
        DividedDifference(At(n - 1).time - At(n - 2).time, time - At(n - 1).time);
    AddEnergyTerm(s, alpha_, At(n - 2).a, At(n - 1).a, At(n).a);
    dirty_ = std::min(dirty_, n - 2);
  } else {
    dirty_ = std::min(dirty_, n);
  }
}

void PositionRecursion::AddFrame(double weight, const std::array<double, 3>& p) {
  if (!(weight > 0)) return;
  const int64_t n = size() - 1;
  Row& r = At(n);
  if (r.weight == 0) ++observed_;
  if (first_observed_ < 0) first_observed_ = n;
  last_observed_ = n;
  r.weight += weight;
  r.a.diag += weight;
  for (int d = 0; d < 3; ++d) r.b[d] += weight * p[d];
  dirty_ = std::min(dirty_, n);
}

const PositionRecursion::Row* PositionRecursion::Band(int64_t j) const {
  return j >= first_ && j >= first_observed_ && first_observed_ >= 0 ? &At(j) : nullptr;
}

namespace {

// Factors row r after p1 and p2 (null before the band) and forward-substitutes its b.
template <typename Row>
bool FactorRow(Row& r, const Row* p1, const Row* p2) {
  r.factor = r.a;
  const double d =
      FactorBandRow(r.factor, p1 ? &p1->factor : nullptr, p2 ? &p2->factor : nullptr);
  if (!(d > 0) || !std::isfinite(d)) return false;
  for (int k = 0; k < 3; ++k) {
    r.z[k] = r.b[k] - (p1 ? r.factor.sub1 * p1->z[k] : 0) - (p2 ? r.factor.sub2 * p2->z[k] : 0);
  }
  return true;
}

}  // namespace

bool PositionRecursion::Refactor() {
  for (int64_t j = std::max({dirty_, first_, first_observed_}); j < size(); ++j) {
    if (!FactorRow(At(j), Band(j - 1), Band(j - 2))) {
      dirty_ = j;
      return false;
    }
  }
  dirty_ = size();
  return true;
}

bool PositionRecursion::FactorClosed() {
  if (closed_factored_) return true;
  const int64_t top = closed_at_;
  closed_factored_ = FactorRow(closed_[0], Band(top - 2), Band(top - 3)) &&
                     FactorRow(closed_[1], &closed_[0], Band(top - 2));
  return closed_factored_;
}

bool PositionRecursion::Solve(int64_t from, absl::Span<double> out) {
  if (!(observed_ >= 2 || (observed_ == 1 && size() == 1)) || !Refactor()) return false;
  // Instants after the newest observed one are an open end, solved from closed_.
  const int64_t top = last_observed_;
  const bool open = top < size() - 1;
  if (open && (closed_at_ != top || !FactorClosed())) return false;
  const Row* top_rows = open ? closed_ : nullptr;
  const int64_t end = from + static_cast<int64_t>(out.size() / 3);
  double start_x[2][3];
  BackSubstitute(top, top_rows, from, end, out, start_x);
  // The open ends on their lines (PointOnLine).
  for (int64_t j = open ? std::max(from, top + 1) : end; j < end; ++j) {
    PointOnLine(At(j).time, newest_time_[1], newest_x_[1], newest_time_[0], newest_x_[0],
                &out[3 * (j - from)]);
  }
  const int64_t start = first_observed_;
  for (int64_t j = from; j < std::min(start, end); ++j) {
    PointOnLine(At(j).time, At(start).time, start_x[0], At(start + 1).time, start_x[1],
                &out[3 * (j - from)]);
  }
  return true;
}

void PositionRecursion::BackSubstitute(int64_t top, const Row* top_rows, int64_t from,
                                       int64_t end, absl::Span<double> out,
                                       double start_x[2][3]) {
  const int64_t start = first_observed_;
  // Down to top - 1 at least, which Predict needs (a lag of 0 asks for the newest), and to the
  // band's first instant when the leading open end is asked for.
  const int64_t low = std::max(first_, from < start ? start : std::min(from, top - 1));
  newest_count_ = static_cast<int>(std::min<int64_t>(2, top + 1 - low));
  // x_j = z_j / D_j - L(j+1,j) x_{j+1} - L(j+2,j) x_{j+2}, from the top instant down.
  double x1[3] = {0, 0, 0}, x2[3] = {0, 0, 0};
  double l1 = 0, l2 = 0;  // L(j+1,j), L(j+2,j)
  double next_sub2 = 0;   // L(j+1,j-1): l2 one row down
  const auto step = [&](const Row& r, int64_t j) {
    for (int k = 0; k < 3; ++k) {
      const double x = (r.z[k] * r.factor.diag - l2 * x2[k]) - l1 * x1[k];
      x2[k] = x1[k];
      x1[k] = x;
    }
    if (j >= from && j < end) std::copy_n(x1, 3, &out[3 * (j - from)]);
    l2 = next_sub2;
    next_sub2 = r.factor.sub2;
    l1 = r.factor.sub1;
  };
  int64_t j = top;
  for (; j >= std::max(low, top - 1); --j) {  // kept for Predict and the open end
    const Row& r = top_rows != nullptr ? top_rows[j - (top - 1)] : At(j);
    step(r, j);
    newest_time_[j + 1 - top] = r.time;
    std::copy_n(x1, 3, newest_x_[j + 1 - top]);
  }
  for (; j >= low; --j) step(At(j), j);
  std::copy_n(x1, 3, start_x[0]);  // instants low and low + 1
  std::copy_n(x2, 3, start_x[1]);
}

bool PositionRecursion::Predict(double time, std::array<double, 3>& out) const {
  if (newest_count_ < 2 || !(newest_time_[1] > newest_time_[0])) return false;
  const double ratio = (time - newest_time_[1]) / (newest_time_[1] - newest_time_[0]);
  for (int d = 0; d < 3; ++d) {
    out[d] = newest_x_[1][d] + ratio * (newest_x_[1][d] - newest_x_[0][d]);
  }
  return true;
}

void PositionRecursion::Retain(int64_t from) {
  int64_t keep = std::max<int64_t>(0, std::min(from, std::min(dirty_, size()) - kKeptRows));
  // closed_ factors after the two rows before it.
  if (closed_at_ >= 0 && !closed_factored_) keep = std::min(keep, closed_at_ - 3);
  if (keep <= first_) return;
  // Dropping once half the rows are dead keeps the erase amortised O(1) per instant.
  if (2 * (keep - first_) < static_cast<int64_t>(rows_.size())) return;
  rows_.erase(rows_.begin(), rows_.begin() + (keep - first_));
  first_ = keep;
}

}  // namespace posefair
