// Fixed-lag fairing of a live track: eq. (22)/(23) re-solved over a sliding window as frames
// arrive, emitted frames held fixed as boundary conditions, each frame out once after `lag`.
#ifndef POSEFAIR_CORE_FIXED_LAG_SMOOTHER_H_
#define POSEFAIR_CORE_FIXED_LAG_SMOOTHER_H_

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/options.h"
#include "core/stream_smoother.h"

namespace posefair {

struct FixedLagOptions {
  // alpha/beta or the cutoffs, tolerance, max_iterations and output_sign, as in batch. Cutoffs
  // (and the default cutoff) are turned into alpha/beta once, with the median step of the first
  // window solved, and kept for the stream. method must be kExact (the paper's descent is a
  // batch reference, far too slow per frame).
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
  // Most frames held at once (memory and work bound); beyond it the oldest come out early.
  int max_pending_frames = 100000;
  // Frames breaking the batch rules are taken as missing instead of ending the stream.
  bool invalid_as_missing = false;
};

class FixedLagSmoother final : public StreamSmoother {
 public:
  // InvalidArgument for bad options (the field named).
  static absl::StatusOr<std::unique_ptr<FixedLagSmoother>> Create(StreamLayout layout,
                                                                 const FixedLagOptions& options);

  // A distinct time among the pending frames, with its value from the latest solve.
  struct Instant {
    double time;
    int frames;
    std::array<double, 3> p;
    std::array<double, 4> q;
  };

  // The pending instants, oldest first, with the latest window solution (what the tests check
  // for optimality; the emitted frames before them are the window's boundary).
  const std::vector<Instant>& pending_instants() const { return instants_; }

  // The weights in use once resolved (after the first solve).
  std::optional<double> alpha() const { return alpha_; }
  std::optional<double> beta() const { return beta_; }

 private:
  FixedLagSmoother(StreamLayout layout, const FixedLagOptions& options);

  // An emitted instant the window keeps as a boundary condition.
  struct Held {
    double time;
    std::array<double, 3> p;
    std::array<double, 4> q;
  };

  absl::Status Accept(const StreamFrame& frame, double instant,
                      std::vector<StreamFrame>& out) override;
  absl::Status EndArrival(std::vector<StreamFrame>& out) override;
  absl::Status Drain(std::vector<StreamFrame>& out) override;

  bool EmissionDue() const;
  absl::Status Solve();
  void EmitFront(std::vector<StreamFrame>& out);
  void EmitAs(const StreamFrame& in, const std::array<double, 3>& p, std::array<double, 4> q,
              std::vector<StreamFrame>& out);

  FixedLagOptions options_;
  std::optional<double> alpha_, beta_;
  std::vector<Held> boundary_;      // the last (up to) two emitted instants, oldest first
  std::vector<StreamFrame> pending_;  // as pushed (own time, own signs), in arrival order
  std::vector<Instant> instants_;   // pending instants, oldest first
  bool solved_ = false;             // instants_ hold the solution of the current window
  size_t warm_instants_ = 0;        // the first these many instants_ hold a solver result
  bool observed_ = false;           // some frame so far had weight > 0
  std::optional<std::array<double, 4>> last_out_q_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_FIXED_LAG_SMOOTHER_H_
