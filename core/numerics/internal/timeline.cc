// Distinct instants of a track: collapses repeated times and checks step uniformity.
#include "core/numerics/internal/timeline.h"

#include <algorithm>
#include <cmath>

namespace posefair {

Timeline::Timeline(absl::Span<const double> time)
    : frame_count_(static_cast<int64_t>(time.size())), instants_(time) {
  bool repeated = false;
  for (size_t k = 1; k < time.size() && !repeated; ++k) repeated = time[k] == time[k - 1];
  if (repeated) {
    owned_instants_.reserve(time.size());
    frame_begin_.reserve(time.size() + 1);
    for (size_t k = 0; k < time.size(); ++k) {
      if (k == 0 || time[k] != time[k - 1]) {
        owned_instants_.push_back(time[k]);
        frame_begin_.push_back(static_cast<int64_t>(k));
      }
    }
    frame_begin_.push_back(frame_count_);
    instants_ = owned_instants_;
  }
  FindUniformStep();
}

Timeline::Timeline(const Timeline& whole, int64_t first, int64_t end)
    : frame_count_(whole.FrameBegin(end) - whole.FrameBegin(first)),
      instants_(whole.instants_.subspan(first, end - first)) {
  if (whole.has_repeated_times()) {
    frame_begin_.reserve(end - first + 1);
    for (int64_t j = first; j <= end; ++j) {
      frame_begin_.push_back(whole.frame_begin_[j] - whole.frame_begin_[first]);
    }
  }
  FindUniformStep();
}

void Timeline::FindUniformStep() {
  if (size() >= 2) {
    uniform_step_ = (instants_.back() - instants_.front()) / static_cast<double>(size() - 1);
    const double tolerance = 1e-9 * uniform_step_;
    for (int64_t j = 0; j + 1 < size(); ++j) {
      if (std::abs(Step(j) - uniform_step_) > tolerance) {
        uniform_ = false;
        break;
      }
    }
  }
}

double Timeline::MedianStep() const {
  if (size() < 2) return 0;
  if (uniform_) return uniform_step_;
  std::vector<double> steps(size() - 1);
  for (int64_t j = 0; j + 1 < size(); ++j) steps[j] = Step(j);
  auto mid = steps.begin() + steps.size() / 2;
  std::nth_element(steps.begin(), mid, steps.end());
  return *mid;
}

}  // namespace posefair
