// Automatic strength on a live track: the recent frames, when a choice of alpha and beta is
// due, and the choice (GCV, then the lag-aware weight) made on a thread of its own.
#ifndef POSEFAIR_CORE_LIVE_INTERNAL_LIVE_STRENGTH_H_
#define POSEFAIR_CORE_LIVE_INTERNAL_LIVE_STRENGTH_H_

#include <deque>
#include <functional>
#include <memory>
#include <optional>

#include "absl/status/statusor.h"
#include "core/batch/options.h"
#include "core/live/stream_smoother.h"

namespace posefair {

// A window of a few frames is too little to judge, so the weights start from those a batch
// request in automatic mode with least squares would choose over the track's recent frames,
// and for a fixed lag end at the lag-aware weight (lag_aware_strength.h) on the same frames.
// Choices come first once kLiveTuneFirstSeconds (and the stream's ChoiceOffset) of stream time
// have arrived since its first observed frame, then every kLiveTuneEverySeconds, each time over the last
// kLiveTuneHistorySeconds (at most kLiveTuneHistoryFrames frames, which bounds the memory and
// the work of one choice). A choice is a batch solve and trial replays (~15 ms for 2000
// frames), so it runs on a thread of its own and takes effect kLiveTuneApplySeconds of stream
// time after its last frame, waiting for it then if it is not done: the stream does not pause,
// and its output does not depend on the machine's speed. The thread keeps its normal
// priority: at SCHED_IDLE, with both cores busy elsewhere, a stream waited 8 s for its starved
// choice, and 3.6 s when it made the choice itself instead (held up by the starved thread,
// most likely through a lock of the allocator's); nice 19 shares that risk.
inline constexpr double kLiveTuneFirstSeconds = 2.0;
inline constexpr double kLiveTuneEverySeconds = 5.0;
inline constexpr double kLiveTuneHistorySeconds = 5.0;
inline constexpr int kLiveTuneHistoryFrames = 2000;
inline constexpr double kLiveTuneApplySeconds = 0.25;
// Streams that start together (a rig's devices) would make their choices at the same stream
// time, and a machine serving many of them then runs every choice at once: 16 x 1 kHz streams
// fell behind their rate by up to 120 ms for the ~0.3 s the 16 choices took (docs/cli.md,
// Latency). So each stream's choices come ChoiceOffset later, in [0, kLiveTuneSpreadSeconds).
inline constexpr double kLiveTuneSpreadSeconds = 1.0;

// The offset of the choices of a stream whose first observed frame (weight > 0) is `first`: a
// hash of its values, so the same data gets the same schedule whatever the machine and the
// wall time. (Trackers that start before they see their bodies send frames alike until then.)
double ChoiceOffset(const StreamFrame& first);

// The weights a choice found. A curve judged on a piece too short for GCV has none (it keeps
// the weight it had).
struct LiveChoice {
  double median_step = 0;  // of the frames judged, for cutoffs and the free past
  std::optional<double> alpha, beta;
  // What the caller's ChoicePreparation made for this choice, if any.
  std::shared_ptr<void> prepared;
};

// What a choice needs besides its weights to take effect cheaply (the estimate at the new
// weights, built from the stream's frames): run after the choice on its thread, reading only
// what it captured, its result handed over in LiveChoice::prepared. It polls `cancelled`
// between its steps, and returns null once it fires. Null: nothing to prepare.
using ChoicePreparation = std::function<std::shared_ptr<void>(
    const LiveChoice&, const std::function<bool()>& cancelled)>;

class LiveStrength {
 public:
  // `smoothing`: tolerance and max_iterations for the choice's solve; its `cancelled` is
  // polled only in Poll (on the caller's thread), never from the choice's thread. lag_seconds:
  // the stream's lag, for the lag-aware weight; none: the batch (GCV) weights themselves.
  // `prepare`, if set, is called in Poll as each choice starts (on the caller's thread, so what
  // it captures is the stream as it is then, whatever the machine's speed); the preparation it
  // returns runs on the choice's thread after the choice, before Poll hands the choice over.
  LiveStrength(StreamLayout layout, const SmoothingOptions& smoothing,
               std::optional<double> lag_seconds = std::nullopt,
               std::function<ChoicePreparation()> prepare = nullptr);
  // Abandons a choice under way and waits for its thread.
  ~LiveStrength();
  LiveStrength(const LiveStrength&) = delete;
  LiveStrength& operator=(const LiveStrength&) = delete;

  // A frame has arrived at `instant` (its stream time).
  void Observe(const StreamFrame& frame, double instant);
  // After each arrival: a choice that takes effect now (nullopt: none, or one that judged too
  // few frames), and starts the next when due. CANCELLED if `smoothing.cancelled` says so.
  absl::StatusOr<std::optional<LiveChoice>> Poll();
  // The stream ends: a choice under way is abandoned (the last frames keep their weights).
  void Abandon();

 private:
  struct Choice;

  StreamLayout layout_;
  SmoothingOptions smoothing_;
  std::optional<double> lag_seconds_;
  std::function<ChoicePreparation()> prepare_;
  std::deque<StreamFrame> history_;   // the recent frames as smoothed (time = their instant)
  // Stream time; none before the first observed frame (a choice would judge nothing).
  std::optional<double> next_start_;
  std::unique_ptr<Choice> running_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_INTERNAL_LIVE_STRENGTH_H_
