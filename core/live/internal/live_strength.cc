// The history is copied for each choice (2000 frames, cheap beside the solve) so the thread
// shares nothing mutable with the stream; it is abandoned through its own flag.
#include "core/live/internal/live_strength.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <future>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "core/batch/smoother.h"
#include "core/live/internal/lag_aware_strength.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {
namespace {

// What a batch request in automatic mode with least squares (and the default gap split)
// chooses on `frames`; nullopt when there are too few to judge.
absl::StatusOr<std::optional<LiveChoice>> Choose(StreamLayout layout,
                                                 const std::vector<StreamFrame>& frames,
                                                 const SmoothingOptions& options,
                                                 std::optional<double> lag) {
  const size_t n = frames.size();
  std::vector<double> time(n), weight(n), position, orientation;
  if (layout.position) position.resize(3 * n);
  if (layout.orientation) orientation.resize(4 * n);
  size_t observed = 0;
  for (size_t k = 0; k < n; ++k) {
    const StreamFrame& f = frames[k];
    time[k] = f.time;
    weight[k] = f.weight;
    observed += f.weight > 0;
    if (layout.position) std::copy_n(f.position.data(), 3, &position[3 * k]);
    if (layout.orientation) std::copy_n(f.orientation.data(), 4, &orientation[4 * k]);
  }
  const Timeline tl(time);
  if (observed < kMinAutomaticInstants || tl.size() < kMinAutomaticInstants) return std::nullopt;
  SmoothingOptions o;
  o.automatic = true;
  o.robust_loss = RobustLoss::kNone;
  o.tolerance = options.tolerance;
  o.max_iterations = options.max_iterations;
  o.cancelled = options.cancelled;
  std::vector<double> position_out(position.size()), orientation_out(orientation.size());
  absl::StatusOr<TrackSummary> s =
      SmoothTrack(TrackView{time, position, orientation, weight, {}}, o,
                  TrackOutput{absl::MakeSpan(position_out), absl::MakeSpan(orientation_out)});
  if (!s.ok()) return s.status();
  LiveChoice choice;
  const double h = tl.MedianStep();
  choice.median_step = h;
  if (s->position.present && s->position.automatic) choice.alpha = s->position.smoothing_weight;
  if (s->orientation.present && s->orientation.automatic) {
    choice.beta = s->orientation.smoothing_weight;
  }
  if (lag && choice.alpha && *choice.alpha > 0) {
    choice.alpha = LagAwarePositionWeight({time, weight, position, position_out}, *choice.alpha,
                                          *lag, h, options.cancelled);
  }
  if (lag && choice.beta && *choice.beta > 0) {
    choice.beta = LagAwareOrientationWeight({time, weight, orientation, orientation_out},
                                            *choice.beta, *lag, h, options.cancelled);
  }
  return choice;
}

}  // namespace

double ChoiceOffset(const StreamFrame& first) {
  // FNV-1a over the bytes of the values.
  uint64_t hash = 14695981039346656037ull;
  const auto mix = [&hash](const double* values, int count) {
    unsigned char bytes[sizeof(double)];
    for (int i = 0; i < count; ++i) {
      std::memcpy(bytes, &values[i], sizeof bytes);
      for (unsigned char b : bytes) hash = (hash ^ b) * 1099511628211ull;
    }
  };
  mix(first.position.data(), 3);
  mix(first.orientation.data(), 4);
  return kLiveTuneSpreadSeconds * static_cast<double>(hash % 1024) / 1024.0;
}

using ChoiceResult = absl::StatusOr<std::optional<LiveChoice>>;

// A choice under way: its result, when it takes effect (stream time), and the flag that
// abandons it (its solve polls the flag as its `cancelled`).
struct LiveStrength::Choice {
  double effective_at = 0;
  std::shared_ptr<std::atomic<bool>> abandon = std::make_shared<std::atomic<bool>>(false);
  std::future<ChoiceResult> result;

  ~Choice() {
    abandon->store(true);
    // A deferred choice (no thread was to be had) has not started: nothing to wait for.
    if (result.valid() &&
        result.wait_for(std::chrono::seconds(0)) != std::future_status::deferred) {
      result.wait();
    }
  }
};

LiveStrength::LiveStrength(StreamLayout layout, const SmoothingOptions& smoothing,
                           std::optional<double> lag_seconds,
                           std::function<ChoicePreparation()> prepare)
    : layout_(layout),
      smoothing_(smoothing),
      lag_seconds_(lag_seconds),
      prepare_(std::move(prepare)) {}

LiveStrength::~LiveStrength() = default;

void LiveStrength::Observe(const StreamFrame& frame, double instant) {
  if (!next_start_ && frame.weight > 0) {
    next_start_ = instant + kLiveTuneFirstSeconds + ChoiceOffset(frame);
  }
  // An invalid frame taken as missing keeps no values: they may be anything.
  history_.push_back(frame.weight > 0 ? frame : StreamFrame{instant, 0});
  history_.back().time = instant;
  while (history_.size() > static_cast<size_t>(kLiveTuneHistoryFrames) ||
         instant - history_.front().time > kLiveTuneHistorySeconds) {
    history_.pop_front();
  }
}

absl::StatusOr<std::optional<LiveChoice>> LiveStrength::Poll() {
  if (history_.empty()) return std::nullopt;
  const double now = history_.back().time;
  std::optional<LiveChoice> effective;
  if (running_ && now >= running_->effective_at - kStreamTimeSlack) {
    // The stream's own cancellation is checked here: the wait is at most one batch solve.
    if (smoothing_.cancelled && smoothing_.cancelled()) {
      return absl::CancelledError("smoothing cancelled");
    }
    ChoiceResult result = running_->result.get();
    running_.reset();
    if (!result.ok()) return result.status();
    effective = *result;
  }
  if (next_start_ && now >= *next_start_ - kStreamTimeSlack) {
    next_start_ = now + kLiveTuneEverySeconds;
    running_ = std::make_unique<Choice>();
    running_->effective_at = now + kLiveTuneApplySeconds;
    // The choice's solve takes its tolerance and iterations from the stream's options, nothing
    // else (their functions stay on this thread).
    SmoothingOptions o;
    o.tolerance = smoothing_.tolerance;
    o.max_iterations = smoothing_.max_iterations;
    // Each poll is also where the choice's thread yields its core: a thread that computes for
    // milliseconds without a system call held a waking stream's thread off its core (16
    // default streams at 1 kHz: beyond-lag p99 5.4-22.6 ms, 2.1-7.5 with the yields here, in
    // the lag-aware trials and in the preparation).
    o.cancelled = [abandon = running_->abandon] {
      std::this_thread::yield();
      return abandon->load();
    };
    const auto choose = [layout = layout_,
                         frames = std::make_shared<const std::vector<StreamFrame>>(
                             history_.begin(), history_.end()),
                         o, lag = lag_seconds_, prepare = prepare_ ? prepare_() : nullptr] {
      ChoiceResult choice = Choose(layout, *frames, o, lag);
      if (prepare && choice.ok() && choice->has_value() && !o.cancelled()) {
        (*choice)->prepared = prepare(**choice, o.cancelled);
      }
      return choice;
    };
    try {
      running_->result = std::async(std::launch::async, choose);
    } catch (const std::system_error&) {
      // No thread to be had (a process at its limit): the choice is made when it is due.
      running_->result = std::async(std::launch::deferred, choose);
    }
  }
  return effective;
}

void LiveStrength::Abandon() { running_.reset(); }

}  // namespace posefair
