// What the live smoothers share: one frame of a stream, the per-frame validation and the
// exactly-once bookkeeping, so fixed-lag fairing and the 1-euro filter behave alike at the edges.
#ifndef POSEFAIR_CORE_LIVE_STREAM_SMOOTHER_H_
#define POSEFAIR_CORE_LIVE_STREAM_SMOOTHER_H_

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"

namespace posefair {

// Slack on comparisons of stream times ("a frame lag later", "a choice is due"): timestamps
// k / rate differ from k h in the last bits, and epoch seconds in a double resolve only
// 0.24 us, so an exact comparison would now and then hold a frame one more frame period.
inline constexpr double kStreamTimeSlack = 1e-6;

// The default bound on a live track's frames not yet out (FixedLagOptions and OneEuroOptions
// max_pending_frames, and the server's --max_stream_pending_frames).
inline constexpr int kDefaultMaxPendingFrames = 20'000;

// One measured frame of a live track, and one smoothed frame coming back. `time` is the
// frame's own timestamp, which the output keeps.
struct StreamFrame {
  double time = 0;
  double weight = 1;  // 0 = missing: the frame still comes back, with the smoothed value there
  std::array<double, 3> position{};
  std::array<double, 4> orientation{1, 0, 0, 0};  // w, x, y, z
};

// Which curves a stream carries; fixed by its first frame.
struct StreamLayout {
  bool position = false;
  bool orientation = false;
};

// Counters a live smoother keeps; the service reports them as stream stats.
struct StreamCounters {
  int64_t frames_in = 0;
  int64_t frames_out = 0;
  int64_t invalid_frames = 0;  // taken as missing (invalid_as_missing)
  double newest_time = 0;      // of the last frame in (its solve time)
  double last_out_time = 0;    // of the last frame out
  int64_t solves = 0;
  double solve_seconds = 0;       // summed over all solves
  double last_solve_seconds = 0;  // of the latest solve
  int64_t iterations = 0;         // solver iterations over all solves (orientations)
  int64_t rejected_frames = 0;    // frames the robust loss treated as outliers (factor < 1/2)
  int64_t tracking_losses = 0;    // losses the track was split at (fixed_lag_smoother.h)
};

// Base of the live smoothers. Push takes frames in arrival order and appends to `out` those
// that became final, oldest first; over Push and Flush every frame pushed comes out exactly
// once, in order, with its own time, and is never revised. A frame breaking the batch rules
// (validation.h) is InvalidArgument naming its index in the stream and the field, and leaves
// the smoother as it was; with invalid_as_missing it is taken as a missing frame instead (at
// the previous frame's instant when its time is unusable) and counted.
class StreamSmoother {
 public:
  StreamSmoother(StreamLayout layout, bool invalid_as_missing)
      : layout_(layout), invalid_as_missing_(invalid_as_missing) {}
  virtual ~StreamSmoother() = default;
  StreamSmoother(const StreamSmoother&) = delete;
  StreamSmoother& operator=(const StreamSmoother&) = delete;

  absl::Status Push(const StreamFrame& frame, std::vector<StreamFrame>& out);
  // Frames that arrived together (one message): the same as pushing them one by one, except
  // that a smoother that solves per arrival solves once, after the last. On an error the
  // frames before the bad one are in.
  absl::Status Push(absl::Span<const StreamFrame> frames, std::vector<StreamFrame>& out);
  // End of stream: everything still held comes out.
  absl::Status Flush(std::vector<StreamFrame>& out);

  const StreamLayout& layout() const { return layout_; }
  const StreamCounters& counters() const { return counters_; }
  // Frames in but not yet out.
  int64_t pending() const { return counters_.frames_in - counters_.frames_out; }

 protected:
  // A valid frame; `instant` is the time it is smoothed at (its own, or the previous frame's
  // for an invalid time taken as missing). May append frames that are final at once.
  virtual absl::Status Accept(const StreamFrame& frame, double instant,
                              std::vector<StreamFrame>& out) = 0;
  // After the frames of one arrival: the per-arrival work (a re-solve), appending what
  // became final.
  virtual absl::Status EndArrival(std::vector<StreamFrame>& /*out*/) { return absl::OkStatus(); }
  virtual absl::Status Drain(std::vector<StreamFrame>& out) = 0;
  // Subclasses record each solve's duration (and solver iterations) here.
  void RecordSolve(double seconds, int iterations = 0);
  void RecordRejected() { ++counters_.rejected_frames; }
  void RecordTrackingLoss() { ++counters_.tracking_losses; }

 private:
  void NoteOut(const std::vector<StreamFrame>& out, size_t before);
  absl::Status PushOne(const StreamFrame& frame, std::vector<StreamFrame>& out);
  absl::Status FinishArrival(std::vector<StreamFrame>& out);

  StreamLayout layout_;
  bool invalid_as_missing_;
  std::optional<double> previous_time_;
  StreamCounters counters_;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_STREAM_SMOOTHER_H_
