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
  rows_.push_back(Row{});
  rows_.back().time = time;
  const int64_t n = size() - 1;
  if (n - 2 >= first_) {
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
  r.weight += weight;
  r.a.diag += weight;
  for (int d = 0; d < 3; ++d) r.b[d] += weight * p[d];
  dirty_ = std::min(dirty_, n);
}

bool PositionRecursion::Refactor() {
  for (int64_t j = std::max(dirty_, first_); j < size(); ++j) {
    Row& r = At(j);
    const Row* p1 = j - 1 >= first_ ? &At(j - 1) : nullptr;
    const Row* p2 = j - 2 >= first_ ? &At(j - 2) : nullptr;
    r.factor = r.a;
    const double d = FactorBandRow(r.factor, p1 ? &p1->factor : nullptr,
                                   p2 ? &p2->factor : nullptr);
    if (!(d > 0) || !std::isfinite(d)) {
      dirty_ = j;
      return false;
    }
    for (int k = 0; k < 3; ++k) {
      r.z[k] = r.b[k] - (p1 ? r.factor.sub1 * p1->z[k] : 0) - (p2 ? r.factor.sub2 * p2->z[k] : 0);
    }
  }
  dirty_ = size();
  return true;
}

bool PositionRecursion::Solve(int64_t from, absl::Span<double> out) {
  if (!(observed_ >= 2 || (observed_ == 1 && size() == 1)) || !Refactor()) return false;
  // Down to the second newest at least, which Predict needs (a lag of 0 asks for the newest).
  const int64_t low = std::max(first_, std::min(from, size() - 2));
  newest_count_ = static_cast<int>(std::min<int64_t>(2, size() - low));
  // x_j = z_j / D_j - L(j+1,j) x_{j+1} - L(j+2,j) x_{j+2}, from the newest instant down.
  double x1[3] = {0, 0, 0}, x2[3] = {0, 0, 0};
  double l1 = 0, l2 = 0;  // L(j+1,j), L(j+2,j)
  double next_sub2 = 0;   // L(j+1,j-1): l2 one row down
  const int64_t end = from + static_cast<int64_t>(out.size() / 3);
  for (int64_t j = size() - 1; j >= low; --j) {
    const Row& r = At(j);
    for (int k = 0; k < 3; ++k) {
      const double x = (r.z[k] * r.factor.diag - l2 * x2[k]) - l1 * x1[k];
      x2[k] = x1[k];
      x1[k] = x;
    }
    if (j >= from && j < end) std::copy_n(x1, 3, &out[3 * (j - from)]);
    if (j + 2 >= size()) {  // the two newest: kept for Predict
      const int slot = static_cast<int>(j + 2 - size());
      newest_time_[slot] = r.time;
      std::copy_n(x1, 3, newest_x_[slot]);
    }
    l2 = next_sub2;
    next_sub2 = r.factor.sub2;
    l1 = r.factor.sub1;
  }
  return true;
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
  const int64_t keep = std::max<int64_t>(0, std::min(from, std::min(dirty_, size()) - kKeptRows));
  if (keep <= first_) return;
  // Dropping once half the rows are dead keeps the erase amortised O(1) per instant.
  if (2 * (keep - first_) < static_cast<int64_t>(rows_.size())) return;
  rows_.erase(rows_.begin(), rows_.begin() + (keep - first_));
  first_ = keep;
}

}  // namespace posefair
