// The fidelity comparison of the auto-strength issue: a real trajectory with seeded noise,
// glitches and gaps, smoothed by posefair's default mode, by posefair at the best cutoff found
// against the truth (an oracle), and by a zero-lag Butterworth at its best cutoff.
#ifndef POSEFAIR_BENCH_FIDELITY_H_
#define POSEFAIR_BENCH_FIDELITY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/batch/options.h"
#include "core/batch/summary.h"
#include "core/batch/track.h"

namespace posefair::fidelity {

struct Motion {
  std::vector<double> time;
  std::vector<double> position;     // 3 per frame
  std::vector<double> orientation;  // 4 per frame (w, x, y, z)
  std::vector<double> weight;       // 1 per frame, or empty

  size_t frames() const { return time.size(); }
  TrackView view() const { return TrackView{time, position, orientation, weight, {}}; }
};

absl::StatusOr<Motion> LoadMotion(const std::string& path);

// A road vehicle at `rate_hz` for `frames` frames (speed 7-13 m/s, a wandering yaw rate, gentle
// hills; heading and pitch as the orientation), seeded: the kind of track GPS receivers and
// KITTI's odometry poses hold.
Motion VehicleTrack(double rate_hz, int frames, unsigned seed);

// An object on a turntable at `rate_hz` for `frames` frames: turning at `spin` rad/s about the
// vertical, 0.3 m from the axis (a steady turn: the truth is a geodesic, so the default mode's
// choice is at the stiff end of its range).
Motion Turntable(double rate_hz, int frames, double spin);

// `m` written as KITTI poses (%.9e, as 3x4 matrices) and read back through the CLI's KITTI
// reader at `rate_hz`: the file format's own rounding and conversions included.
absl::StatusOr<Motion> ThroughKittiFile(const Motion& m, double rate_hz);

enum class Scenario {
  kNoise,     // Gaussian noise: 2 mm per position axis, 0.5 degrees per rotation axis
  kGlitches,  // the same, plus 1% of frames displaced by 5 cm and turned by 20 degrees
  kGaps,      // the glitches, plus three runs of 0.5 s with weight 0
};
const char* ScenarioName(Scenario s);

// The truth corrupted as the scenario says, seeded. `in_gap` (optional) marks the weight-0
// frames.
Motion Corrupt(const Motion& truth, Scenario scenario, unsigned seed,
               std::vector<uint8_t>* in_gap = nullptr);

// RMS position error in mm and RMS angle in degrees against the truth over the frames where
// mask is `select` (every frame when mask is empty).
struct Errors {
  double position_mm = 0;
  double angle_deg = 0;
};
Errors Compare(const Motion& truth, const Motion& estimate, const std::vector<uint8_t>& mask = {},
               uint8_t select = 1);

// An independent record of the same run (a motion-capture truth beside a SLAM estimate),
// resampled at `estimate`'s instants (linear / slerp between capture frames at most 50 ms
// apart) and moved into the estimate's frame by the rigid fit (Umeyama, no scale) of the
// estimate's positions to it. `mask` is 1 where the capture covers the instant. Fitted once on
// the unsmoothed estimate, so every smoother is scored in the same frame.
struct Reference {
  Motion motion;
  std::vector<uint8_t> mask;
};
absl::StatusOr<Reference> ResampleReference(const Motion& capture, const Motion& estimate);

// posefair's SmoothTrack; the summary optional.
absl::StatusOr<Motion> Smooth(const Motion& in, const SmoothingOptions& options,
                              TrackSummary* summary = nullptr);

// A second-order Butterworth low-pass run forward and backward (zero phase, gain 1/2 at the
// cutoff like posefair's cutoff mapping), at the median step, with odd reflection at the
// ends. Weight-0 frames are first filled by linear interpolation (slerp for orientations);
// quaternion components are filtered after making signs continuous, then renormalised.
Motion Butterworth(const Motion& in, double position_cutoff_hz, double orientation_cutoff_hz);

// One row of the table: errors of the three methods and the cutoffs the scans found.
struct Row {
  Errors automatic;
  Errors oracle;
  Errors butterworth;
  double oracle_position_hz = 0, oracle_orientation_hz = 0;
  double butterworth_position_hz = 0, butterworth_orientation_hz = 0;
  double automatic_position_hz = 0, automatic_orientation_hz = 0;
  int64_t outliers = 0;  // position + orientation, from the automatic mode
  // Gaps only: the automatic mode's errors on the filled and on the observed frames.
  Errors filled;
  Errors observed;
  // Gaps only: the minimum-energy fill of the noise-free truth itself (alpha = beta = 0 with
  // the same gaps) on the filled frames: what no energy-based fill can beat.
  Errors truth_fill;
  // Gaps only: the corrupted input's own error on the observed frames (what the tracker
  // delivered there, glitches included).
  Errors raw_observed;
};

// Zero-phase second-order Butterworth over one column of `values` (stride `stride`, n rows,
// step h), what Blender's and MotionBuilder's Butterworth filters do: the two-way gain is 1/2
// at cutoff_hz, posefair's convention.
void FiltFilt(double* values, int64_t stride, int64_t n, double cutoff_hz, double h);

// Runs one file and scenario; `scan_points` cutoffs (log-spaced from 0.2 Hz, or 0.02 Nyquist
// when lower, to 0.9 Nyquist of the median step) for the oracle and the Butterworth.
std::vector<double> ScanCutoffs(double median_step, int points);
double MedianStep(const std::vector<double>& t);

absl::StatusOr<Row> Evaluate(const Motion& truth, Scenario scenario, unsigned seed,
                             int scan_points);

}  // namespace posefair::fidelity

#endif  // POSEFAIR_BENCH_FIDELITY_H_
