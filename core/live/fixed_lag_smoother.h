// Fixed-lag fairing of a live track: each frame comes out once, after the lag, at the exact
// fixed-lag estimate: the batch optimum of eq. (22)/(23) over every frame so far, at that frame.
#ifndef POSEFAIR_CORE_LIVE_FIXED_LAG_SMOOTHER_H_
#define POSEFAIR_CORE_LIVE_FIXED_LAG_SMOOTHER_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/batch/options.h"
#include "core/live/internal/live_strength.h"
#include "core/live/stream_smoother.h"
#include "core/numerics/quaternion.h"

namespace posefair {

// Emitted instants kept with their frames: when the automatic strength changes a weight, the
// estimate is rebuilt from them as they were when the choice started, on the choice's thread
// (the past before them is then forgotten; its influence on the instants still to come out
// has decayed well below the noise by then).
inline constexpr int64_t kRebuildInstants = 2048;
// The robust loss on streams: the noise scale is taken from this many recent prediction
// residuals, once at least kRobustMinResiduals are in, and renewed every kRobustRescaleEvery
// frames.
inline constexpr size_t kRobustHistory = 256;
inline constexpr size_t kRobustMinResiduals = 32;
inline constexpr int64_t kRobustRescaleEvery = 16;
// The gate compares a frame with the last solve's newest estimates extrapolated, and a solve
// runs once per arrival and only when a frame is due: within a message of many frames, or for
// a lag after a gap, the extrapolation would reach far ahead (at 1 kHz, messages of 1000 frames
// had 27 of 104 glitches flagged). Once more instants than this have arrived since the last
// solve, the newest are solved again for the gate (nothing is emitted).
inline constexpr int64_t kRobustRefreshInstants = 8;
// A curve's gate opens after a run of rejected frames spanning at least this long (and this many
// frames): the data has moved (a tracker's relocalisation, a real step) and the prediction is
// what is off. Its frames then enter at their own weight until kGateRunFrames in a row are
// within the gate again. A glitch shorter than the run is rejected whole.
inline constexpr double kGateRunSeconds = 0.05;
inline constexpr int kGateRunFrames = 4;

// The weights one frame enters the estimate with, per curve: its own weight times the robust
// loss's factor (its own weight alone under least squares, and before the weights are resolved).
// `frame` is its index in the stream, from 0; `rejected`: the robust loss treated it as an
// outlier (a curve's factor under 1/2), as counted in StreamCounters::rejected_frames.
struct FrameWeights {
  int64_t frame = 0;
  double position = 0;
  double orientation = 0;
  bool rejected = false;
};

struct FixedLagOptions {
  // alpha/beta or the cutoffs and output_sign, as in batch; tolerance and max_iterations serve
  // the automatic strength's batch solves. Cutoffs (and the default cutoff) are turned into
  // alpha/beta once, with the median step of the first frames, and kept for the stream;
  // `automatic` re-chooses them (live_strength.h). method must be kExact (the paper's descent
  // is a batch reference, far too slow per frame). robust_loss, as in batch (Huber when no
  // weight or cutoff is named), gates each arriving frame by its distance from where the curve
  // was heading (kRobustHistory recent distances give the scale). max_gap_seconds, as in batch
  // (the default-mode rule with the stream's median step when no weight is named), splits the
  // stream at tracking losses (below). The resolutions are batch only. `cancelled` is only
  // called from the thread that pushes frames.
  SmoothingOptions smoothing;
  // A frame comes out once a frame at least lag_seconds later in stream time has arrived (and
  // lag_frames frames after it). >= 0; 0 with lag_frames = 0 emits each frame as it arrives
  // (a causal smoother). Default 0.1 s.
  double lag_seconds = 0.1;
  // Frames that must have arrived after a frame before it comes out. >= 0. Default 0.
  int lag_frames = 0;
  // Longest span of frames not yet out, in seconds; older frames come out early, which bounds
  // the work per frame when lag_frames is large and the rate low. 0 (default): no bound;
  // otherwise >= lag_seconds.
  double window_seconds = 0;
  // Most frames not yet out at once (memory and work bound); beyond it the oldest come out
  // early.
  int max_pending_frames = kDefaultMaxPendingFrames;
  // Frames breaking the batch rules are taken as missing instead of ending the stream.
  bool invalid_as_missing = false;
  // Optional: called once per frame pushed, on the pushing thread, as the frame is weighed
  // (before it comes out). Says which frames the robust loss cut and by how much; every frame
  // out is the batch optimum of the frames so far at these weights.
  std::function<void(const FrameWeights&)> weighed;
};

// Tracking losses: where an observed frame (weight > 0) comes more than the max gap after the
// one before it (or after the stream's first instant), the stream splits as a batch track
// does. Every frame before it comes out at once (the energy never bridges the loss, so the
// future cannot change them), the missing instants of the loss take the value of the nearer
// end (the last estimate before it, or the new frame), and the estimate starts again from the
// new frame, keeping the gate's noise scale. While a loss is open and longer than the max gap,
// its missing frames take the last estimate before it. So every frame out is still the batch
// optimum, with the batch's split, of the frames so far. Frames out before anything was
// observed (at the flush, or forced by max_pending_frames) have no optimum: they come out as
// they went in, as the 1-euro filter's do.
//
// Class invariant: instants_ holds the instants not yet out, oldest first, with pending_ their
// frames in arrival order; once the weights are resolved, the recursions have been given every
// frame pushed since they were (re)built, and history_ keeps the frames of up to
// kRebuildInstants instants before the pending ones.
class FixedLagSmoother final : public StreamSmoother {
 public:
  // InvalidArgument for bad options (the field named).
  static absl::StatusOr<std::unique_ptr<FixedLagSmoother>> Create(StreamLayout layout,
                                                                  const FixedLagOptions& options);
  ~FixedLagSmoother() override;

  // The weights in use once resolved (once the first frames are due or three instants in).
  std::optional<double> alpha() const { return alpha_; }
  std::optional<double> beta() const { return beta_; }
  // Automatic strength: how many choices of the weights have taken effect so far.
  int64_t tunings() const { return tunings_; }
  // The first frame (its index in the stream, from 0) of those the estimate is the batch
  // optimum of: frames before it are forgotten (a rebuild at a choice, or a split). 0 until
  // the recursions are built.
  int64_t estimated_from_frame() const;

 private:
  FixedLagSmoother(StreamLayout layout, const FixedLagOptions& options);

  absl::Status Accept(const StreamFrame& frame, double instant,
                      std::vector<StreamFrame>& out) override;
  absl::Status EndArrival(std::vector<StreamFrame>& out) override;
  absl::Status Drain(std::vector<StreamFrame>& out) override;

  // A distinct time not yet out: its index among all instants so far and its frames.
  struct Instant {
    double time;
    int64_t index;
    int frames;
    bool observed;  // some frame of it has weight > 0
  };
  // A frame as the recursions take it: at its instant's time, with the weight each curve gives
  // it (its own, times the robust factor).
  struct Kept {
    int64_t instant;
    StreamFrame frame;
    double position_weight;
    double orientation_weight;
    int64_t index;  // of the frame in the stream, from 0
  };
  struct Recursions;  // fixed_lag_smoother.cc
  struct Prepared;    // fixed_lag_smoother.cc
  // The robust loss's state for one curve: recent prediction residuals and their scale.
  struct RobustCurve {
    std::deque<Vec3> residuals;
    double sigma = 0;
    bool open = false;      // the gate lets every frame in at its own weight
    int64_t run = 0;        // consecutive frames outside the gate (inside it, while open)
    double run_begin = 0;   // the first one's instant
    // A new piece (a split at a tracking loss) starts with the gate shut; the scale stays.
    void ShutGate() { open = false, run = 0; }
  };

  // Whether pending instant k would be due once the k before it are out (`frames_before`
  // their frames), and how many from the front are due now.
  bool Due(size_t k, size_t frames_before) const;
  size_t DueCount() const;
  // Turns the named weights or cutoffs (or the default cutoff) into alpha_ and beta_.
  absl::Status ResolveWeights(double median_step);
  // Automatic strength: the weights a choice found, from now on, with the recursions its
  // thread built (Prepare) when they fit the stream as it is now.
  absl::Status Apply(const LiveChoice& choice);
  // As a choice starts: the recursions at its weights, to be built on its thread from the kept
  // and pending frames as they are now (none before the weights are resolved).
  ChoicePreparation Prepare() const;
  // Takes the prepared recursions and gives them the frames kept since they were snapshot;
  // false (taking nothing) when they do not fit: the stream split since, or they are at other
  // weights than alpha_ and beta_.
  bool TakePrepared(Prepared& prepared);
  // (Re)builds the recursions from the kept and pending frames.
  void Rebuild();
  // The instant of the oldest frame kept (history_, else pending_), or the next one.
  int64_t OldestKeptInstant() const;
  // The frame at `instant` as the recursions take it: with the robust loss, each curve's weight
  // is cut by the IRLS factor of its distance from where the curve was heading (an innovation
  // gate). Counts a frame that either curve treats as an outlier, and tells options_.weighed.
  Kept Weigh(const StreamFrame& frame, double instant);
  // The gate itself, on k's weights; whether either curve treated the frame as an outlier.
  bool Gate(const StreamFrame& frame, double instant, Kept& k);
  // Solves the recursions' newest instants, for the gate's prediction (kRobustRefreshInstants).
  void RefreshPrediction();
  // The curve's IRLS factor for a residual at `instant` (data minus prediction; for orientations
  // in the prediction's tangent space), which joins its recent residuals; 1 while the curve's
  // gate is open (kGateRunSeconds).
  double CurveFactor(RobustCurve& curve, const Vec3& residual, double instant);
  // The values of the first `count` pending instants (3 and 4 doubles each), recording the solve.
  void Estimate(size_t count, std::vector<double>& p, std::vector<double>& q);
  // The due instants out (all: every pending one).
  void EmitDue(std::vector<StreamFrame>& out, bool all);
  // The first `count` pending instants out; `next` is the first frame after a tracking loss
  // when the stream splits before it.
  void EmitFront(size_t count, const StreamFrame* next, std::vector<StreamFrame>& out);
  // The max gap in effect (MaxGap in gaps.h), once the weights are resolved or one is named.
  std::optional<double> MaxGapNow() const;
  // Whether an observed frame at `instant` ends a tracking loss, and the split there.
  bool EndsATrackingLoss(double instant) const;
  void Split(const StreamFrame& frame, double instant, std::vector<StreamFrame>& out);
  // Overwrites the values of the first `count` pending instants that lie in a tracking loss
  // (after the newest observed instant, once the loss is longer than the max gap, or before
  // `next`) with those of the nearer end.
  void HoldAcrossLoss(size_t count, const StreamFrame* next, std::vector<double>& p,
                      std::vector<double>& q) const;
  void EmitAs(const StreamFrame& in, const std::array<double, 3>& p, std::array<double, 4> q,
              std::vector<StreamFrame>& out);

  FixedLagOptions options_;
  std::optional<double> alpha_, beta_;
  double median_step_ = 0;
  // A frame not yet out: as pushed (own time, own signs: what goes out) and as the recursions
  // take it.
  struct Pending {
    StreamFrame pushed;
    Kept kept;
  };
  std::deque<Pending> pending_;  // in arrival order
  std::deque<Instant> instants_;    // pending instants, oldest first
  std::deque<Kept> history_;         // frames of emitted instants kept for a rebuild
  int64_t instant_count_ = 0;        // instants so far
  std::unique_ptr<Recursions> recursions_;
  int64_t splits_ = 0;                  // tracking losses so far
  struct LastOut {
    double time;
    std::array<double, 3> p;
    std::array<double, 4> q;
  };
  std::optional<LastOut> last_out_;  // the newest emitted instant, as it went out
  double first_time_ = 0;            // of the stream's first instant
  std::optional<double> last_observed_time_;  // of the newest observed instant, if any
  std::optional<LastOut> last_observed_out_;  // the newest observed instant out, as it went
  std::optional<std::array<double, 4>> last_out_q_;
  std::unique_ptr<LiveStrength> live_;  // automatic strength, if asked for
  RobustLoss robust_ = RobustLoss::kNone;
  RobustCurve robust_position_, robust_orientation_;
  int64_t frames_weighed_ = 0;
  int64_t solved_instants_ = 0;  // instant_count_ at the last solve
  int64_t tunings_ = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_FIXED_LAG_SMOOTHER_H_
