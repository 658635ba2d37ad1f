// Validation, invalid-as-missing and counting around the live smoothers' Accept/Drain.
#include "core/live/stream_smoother.h"

#include <cmath>

#include "core/batch/internal/validation.h"
#include "core/numerics/status_macros.h"

namespace posefair {

absl::Status StreamSmoother::Push(const StreamFrame& frame, std::vector<StreamFrame>& out) {
  RETURN_IF_ERROR(PushOne(frame, out));
  return FinishArrival(out);
}

absl::Status StreamSmoother::Push(absl::Span<const StreamFrame> frames,
                                  std::vector<StreamFrame>& out) {
  absl::Status first_error;
  for (const StreamFrame& f : frames) {
    first_error = PushOne(f, out);
    if (!first_error.ok()) break;
  }
  // The frames taken before a bad one still get their arrival's solve.
  const absl::Status s = FinishArrival(out);
  return first_error.ok() ? s : first_error;
}

absl::Status StreamSmoother::FinishArrival(std::vector<StreamFrame>& out) {
  const size_t before = out.size();
  const absl::Status s = EndArrival(out);
  NoteOut(out, before);
  return s;
}

absl::Status StreamSmoother::PushOne(const StreamFrame& frame, std::vector<StreamFrame>& out) {
  const size_t before = out.size();
  const absl::Status valid =
      ValidateFrame(counters_.frames_in, frame.time, previous_time_, frame.weight,
                    layout_.position ? frame.position.data() : nullptr,
                    layout_.orientation ? frame.orientation.data() : nullptr);
  StreamFrame taken = frame;
  double instant = frame.time;
  if (!valid.ok()) {
    if (!invalid_as_missing_) return valid;
    ++counters_.invalid_frames;
    taken.weight = 0;
    const bool time_usable =
        std::isfinite(frame.time) && (!previous_time_ || frame.time >= *previous_time_);
    if (!time_usable) instant = previous_time_.value_or(0.0);
  }
  ++counters_.frames_in;
  previous_time_ = instant;
  counters_.newest_time = instant;
  const absl::Status s = Accept(taken, instant, out);
  NoteOut(out, before);
  return s;
}

absl::Status StreamSmoother::Flush(std::vector<StreamFrame>& out) {
  const size_t before = out.size();
  const absl::Status s = Drain(out);
  NoteOut(out, before);
  return s;
}

void StreamSmoother::NoteOut(const std::vector<StreamFrame>& out, size_t before) {
  counters_.frames_out += static_cast<int64_t>(out.size() - before);
  for (size_t k = out.size(); k > before; --k) {
    if (std::isfinite(out[k - 1].time)) {  // an invalid time taken as missing may be NaN
      counters_.last_out_time = out[k - 1].time;
      break;
    }
  }
}

void StreamSmoother::RecordSolve(double seconds, int iterations) {
  ++counters_.solves;
  counters_.iterations += iterations;
  counters_.solve_seconds += seconds;
  counters_.last_solve_seconds = seconds;
}

}  // namespace posefair
