// The 1-euro filter (Casiez, Roussel, Vogel, CHI 2012): the zero-lag option for live tracks, an
// adaptive first-order low-pass, for positions and, on the sphere, for orientations.
#ifndef POSEFAIR_CORE_LIVE_ONE_EURO_FILTER_H_
#define POSEFAIR_CORE_LIVE_ONE_EURO_FILTER_H_

#include <array>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/batch/options.h"
#include "core/live/stream_smoother.h"
#include "core/numerics/quaternion.h"

namespace posefair {

// Each step low-passes the value with cutoff fc = min_cutoff_hz + speed_coefficient * |speed|,
// the speed itself low-passed with derivative_cutoff_hz; a low-pass of cutoff fc over a step
// dt moves the fraction a = 1 / (1 + 1 / (2 pi fc dt)) of the way to the new value.
struct OneEuroOptions {
  // Cutoff at rest, Hz: lower removes more jitter when still, and lags more. > 0. Default 1.
  double min_cutoff_hz = 1.0;
  // Growth of the position cutoff with speed, Hz per m/s (the paper's beta): higher follows
  // fast motion with less lag. >= 0. Default 50.
  double speed_coefficient = 50;
  // The same for orientations, Hz per rad/s. >= 0. Default 10.
  double orientation_speed_coefficient = 10;
  // Cutoff of the speed estimate, Hz. > 0. Default 3.
  double derivative_cutoff_hz = 3.0;
  // The defaults are the best of a grid on freiburg1_xyz (hand-held, 2 mm and 0.5 deg noise;
  // bench/stream_quality_bench.cc): tune them per device, they trade jitter against lag.
  // Sign convention of the output quaternions, as in batch.
  OutputSign output_sign = OutputSign::kContinuous;
  bool invalid_as_missing = false;
  // Most frames held before the first observed one; beyond it the oldest come out as sent.
  // >= 1.
  int max_pending_frames = kDefaultMaxPendingFrames;
};

// Orientations: the speed is the rotation vector log(q_prev^-1 q) / dt (rad/s) and the step is
// slerp(q_prev, q, a) = q_prev exp(a log(q_prev^-1 q)), the shortest way, so input sign flips
// do not matter. Every frame comes out as it arrives, except frames before the first observed
// one, which wait for it (there is nothing to estimate them from; beyond max_pending_frames the
// oldest come out as sent). A missing frame holds the
// estimate; several frames of one instant get the first one's value; a stream with nothing
// observed comes back as it went in.
class OneEuroFilter final : public StreamSmoother {
 public:
  static absl::StatusOr<std::unique_ptr<OneEuroFilter>> Create(StreamLayout layout,
                                                               const OneEuroOptions& options);

  // The fraction a low-pass of cutoff `cutoff_hz` moves over a step of `dt` seconds.
  static double SmoothingFactor(double cutoff_hz, double dt);

 private:
  OneEuroFilter(StreamLayout layout, const OneEuroOptions& options);

  absl::Status Accept(const StreamFrame& frame, double instant,
                      std::vector<StreamFrame>& out) override;
  absl::Status Drain(std::vector<StreamFrame>& out) override;
  void Emit(const StreamFrame& in, std::vector<StreamFrame>& out);

  OneEuroOptions options_;
  bool started_ = false;
  double previous_instant_ = 0;
  Vec3 position_ = Vec3::Zero();
  Vec3 velocity_ = Vec3::Zero();  // m/s, low-passed
  Quat orientation_ = Quat::Identity();
  Vec3 angular_velocity_ = Vec3::Zero();  // rad/s, low-passed
  std::deque<StreamFrame> leading_;       // missing frames before the first observed one
  std::optional<std::array<double, 4>> last_out_q_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_ONE_EURO_FILTER_H_
