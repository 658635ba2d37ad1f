// The distinct instants of a track and the divided second differences over them (docs/method.md,
// "Non-uniform time steps"): the one place that knows how frames map to energy terms.
#ifndef POSEFAIR_CORE_NUMERICS_INTERNAL_TIMELINE_H_
#define POSEFAIR_CORE_NUMERICS_INTERNAL_TIMELINE_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace posefair {

// Coefficients of one energy term: the divided difference at instant i is
// a * x_{i-1} + b * x_i + c * x_{i+1} with c_i = 2 / (h_{i-1} + h_i), a = c_i / h_{i-1},
// c = c_i / h_i, b = -(a + c). With constant h it is (x_{i+1} - 2 x_i + x_{i-1}) / h^2, eq. (15).
struct SecondDifference {
  double a;
  double b;
  double c;
};

// The energy term between steps h0 = t_i - t_{i-1} and h1 = t_{i+1} - t_i (both > 0).
inline SecondDifference DividedDifference(double h0, double h1) {
  // a = 2 / ((h0 + h1) h0), c = 2 / ((h0 + h1) h1), with one division: it runs per row.
  const double r = 2.0 / (h0 * h1 * (h0 + h1));
  const double a = r * h1;
  const double c = r * h0;
  return {a, -(a + c), c};
}

// The point (3 values) at time t on the line through (t_at, x_at) and (t_other, x_other):
// every divided difference along it is zero, so it is the optimum of an open end, instants
// before the first observed one or after the last (docs/method.md, "Open ends").
inline void PointOnLine(double t, double t_at, const double* x_at, double t_other,
                        const double* x_other, double* x) {
  const double ratio = (t - t_at) / (t_at - t_other);
  for (int d = 0; d < 3; ++d) x[d] = x_at[d] + ratio * (x_at[d] - x_other[d]);
}

// Frames with equal times are several measurements of one instant: each keeps its distance
// term, but the energy sees the instant once and every frame of it gets the same output.
// Times must already be validated (finite, non-decreasing). Views `time`; owns storage only
// when the track has repeated times.
class Timeline {
 public:
  explicit Timeline(absl::Span<const double> time);
  // Instants [first, end) of `whole` (0 <= first < end <= whole.size()) as a timeline of their
  // own: instant j here is first + j there, frame k is whole's FrameBegin(first) + k. Views
  // whole's instants, which must outlive it.
  Timeline(const Timeline& whole, int64_t first, int64_t end);
  Timeline(const Timeline&) = delete;  // instants_ may view owned_instants_
  Timeline& operator=(const Timeline&) = delete;

  // Number of distinct instants m.
  int64_t size() const { return static_cast<int64_t>(instants_.size()); }
  int64_t frame_count() const { return frame_count_; }
  bool has_repeated_times() const { return !frame_begin_.empty(); }

  absl::Span<const double> instants() const { return instants_; }
  // Frames [FrameBegin(j), FrameBegin(j + 1)) are the measurements of instant j.
  int64_t FrameBegin(int64_t j) const { return frame_begin_.empty() ? j : frame_begin_[j]; }

  // h_j = t_{j+1} - t_j > 0 over instants.
  double Step(int64_t j) const { return instants_[j + 1] - instants_[j]; }
  // True when every step equals the mean step to 1e-9 relative (times written as t0 + k h differ
  // in the last bits; no tracker's clock is that exact). The position solver then uses the
  // Toeplitz system of the mean step, a change of the problem far below timing noise.
  bool uniform() const { return uniform_; }
  double UniformStep() const { return uniform_step_; }
  // The median step, which sets the scale of cutoff <-> alpha/beta and the Nyquist limit.
  double MedianStep() const;

  // Energy term at instant i, 1 <= i <= m - 2.
  SecondDifference Difference(int64_t i) const { return DividedDifference(Step(i - 1), Step(i)); }

 private:
  // Sets uniform_ and uniform_step_ from instants_.
  void FindUniformStep();

  int64_t frame_count_;
  absl::Span<const double> instants_;
  std::vector<double> owned_instants_;
  std::vector<int64_t> frame_begin_;  // m + 1 entries when times repeat, else empty
  bool uniform_ = true;
  double uniform_step_ = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_INTERNAL_TIMELINE_H_
