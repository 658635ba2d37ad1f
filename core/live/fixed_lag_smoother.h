// Fixed-lag fairing of a live track: eq. (22)/(23) re-solved over a sliding window as frames
// arrive, older emitted frames held fixed as boundary conditions, each frame out once after lag.
#ifndef POSEFAIR_CORE_LIVE_FIXED_LAG_SMOOTHER_H_
#define POSEFAIR_CORE_LIVE_FIXED_LAG_SMOOTHER_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/batch/options.h"
#include "core/live/internal/live_strength.h"
#include "core/live/stream_smoother.h"

namespace posefair {

// The default bound on a live track's frames not yet out (FixedLagOptions::max_pending_frames,
// and the server's --max_stream_pending_frames).
inline constexpr int kDefaultMaxPendingFrames = 20'000;

// The window's free past: emitted instants stay free (solved with their data) until they and
// the lag span this many periods of the stiffer curve's cutoff, and at most kMaxPastInstants of
// them (the work per frame). Measured on freiburg1_xyz with 2 mm noise: a causal 6 Hz stream
// went from 8.5 mm RMS (worse than its input) to 2.1; 1.5 Hz at 30 ms from 317 mm to 5.5.
inline constexpr double kFreeSpanPeriods = 0.3;
inline constexpr size_t kMaxPastInstants = 512;

struct FixedLagOptions {
  // alpha/beta or the cutoffs, tolerance, max_iterations and output_sign, as in batch. Cutoffs
  // (and the default cutoff) are turned into alpha/beta once, with the median step of the first
  // window solved, and kept for the stream; `automatic` re-chooses them (live_strength.h). method
  // must be kExact (the paper's descent is a batch reference, far too slow per frame); the
  // robust loss, max_gap_seconds and the resolutions are batch only (they judge a whole track). `cancelled` is
  // only called from the thread that pushes frames.
  SmoothingOptions smoothing;
  // A frame comes out once a frame at least lag_seconds later in stream time has arrived (and
  // lag_frames frames after it). >= 0; 0 with lag_frames = 0 emits each frame as it arrives
  // (a causal smoother). Default 0.1 s.
  double lag_seconds = 0.1;
  // Frames that must have arrived after a frame before it comes out. >= 0. Default 0.
  int lag_frames = 0;
  // Longest span of frames still free in the window, in seconds; older frames come out early,
  // which bounds the work per frame when lag_frames is large and the rate low. 0 (default): no
  // bound; otherwise >= lag_seconds.
  double window_seconds = 0;
  // Most frames not yet out at once (memory and work bound); beyond it the oldest come out
  // early. The window also keeps the frames of up to kMaxPastInstants emitted instants.
  int max_pending_frames = kDefaultMaxPendingFrames;
  // Frames breaking the batch rules are taken as missing instead of ending the stream.
  bool invalid_as_missing = false;
};

class FixedLagSmoother final : public StreamSmoother {
 public:
  // InvalidArgument for bad options (the field named).
  static absl::StatusOr<std::unique_ptr<FixedLagSmoother>> Create(StreamLayout layout,
                                                                  const FixedLagOptions& options);

  // A distinct time among the window's free frames, with its value from the latest solve.
  struct Instant {
    double time;
    int frames;
    std::array<double, 3> p;
    std::array<double, 4> q;
  };
  // An instant the window holds fixed: a boundary condition.
  struct Held {
    double time;
    std::array<double, 3> p;
    std::array<double, 4> q;
  };

  // The window, oldest first (what the tests check for optimality): up to two fixed instants,
  // then the free ones: the recent past (already out, still solved with their data, so that a
  // short lag does not leave each new frame to the extrapolation of fixed outputs: that
  // recursion is lightly damped and amplifies noise) and the pending instants.
  absl::Span<const Held> boundary_instants() const { return boundary_; }
  absl::Span<const Instant> free_instants() const { return instants_; }
  absl::Span<const Instant> pending_instants() const {
    return absl::MakeConstSpan(instants_).subspan(emitted_instants_);
  }
  // How many emitted instants stay free (see kFreeSpanPeriods): 0 for the default 6 Hz and
  // 0.1 s, which span 0.3 of a period already. Known after the first solve.
  size_t past_instants() const { return past_instants_; }

  // The weights in use once resolved (after the first solve).
  std::optional<double> alpha() const { return alpha_; }
  std::optional<double> beta() const { return beta_; }
  // Automatic strength: how many choices of the weights have taken effect so far.
  int64_t tunings() const { return tunings_; }

 private:
  FixedLagSmoother(StreamLayout layout, const FixedLagOptions& options);

  absl::Status Accept(const StreamFrame& frame, double instant,
                      std::vector<StreamFrame>& out) override;
  absl::Status EndArrival(std::vector<StreamFrame>& out) override;
  absl::Status Drain(std::vector<StreamFrame>& out) override;

  bool EmissionDue() const;
  size_t PastInstants(double alpha, double beta, double h) const;
  // Turns the named weights or cutoffs (or the default cutoff) into alpha_ and beta_.
  absl::Status ResolveWeights(double median_step);
  // Automatic strength: the weights a choice found, from now on.
  absl::Status Apply(const LiveChoice& choice);
  // Re-solves the window: boundary instants fixed, free instants from their frames.
  absl::Status Solve();
  struct Window;  // the window's columns, boundary first (fixed_lag_smoother.cc)
  Window BuildWindow() const;
  void EmitFront(std::vector<StreamFrame>& out);
  void EmitAs(const StreamFrame& in, const std::array<double, 3>& p, std::array<double, 4> q,
              std::vector<StreamFrame>& out);

  FixedLagOptions options_;
  std::optional<double> alpha_, beta_;
  std::vector<Held> boundary_;  // two fixed instants before the free ones, oldest first
  // The window's free frames, as pushed (own time, own signs), in arrival order: the recent
  // past (already emitted, still solved with their data so the estimate at the front sees
  // them) then the pending frames.
  std::vector<StreamFrame> frames_;
  std::vector<Instant> instants_;  // the free instants, oldest first
  size_t emitted_instants_ = 0;    // the first these many instants_ (and their frames) are out
  size_t emitted_frames_ = 0;
  size_t past_instants_ = 0;  // how many emitted instants stay free
  Held last_out_{};           // the newest emitted instant, as it went out
  bool solved_ = false;       // instants_ hold the solution of the current window
  size_t warm_instants_ = 0;  // the first these many instants_ hold a solver result
  bool observed_ = false;     // some frame so far had weight > 0
  std::optional<std::array<double, 4>> last_out_q_;
  std::unique_ptr<LiveStrength> live_;  // automatic strength, if asked for
  int64_t tunings_ = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_FIXED_LAG_SMOOTHER_H_
