// The window: the held boundary instants then the free frames (recent past, then pending),
// solved with the batch solvers (curve_fairing.h), the boundary fixed, warm-started.
#include "core/live/fixed_lag_smoother.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/batch/internal/curve_fairing.h"
#include "core/batch/internal/initial_guess.h"
#include "core/batch/internal/sign.h"
#include "core/batch/internal/smoothing_weight.h"
#include "core/batch/internal/validation.h"
#include "core/batch/smoother.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/internal/timeline.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

// Eq. (22)/(23) couple three consecutive instants, so two fixed ones carry all the past.
constexpr size_t kBoundaryInstants = 2;

absl::Status OptionError(const char* name, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("option ", name, ": ", what));
}

}  // namespace

absl::StatusOr<std::unique_ptr<FixedLagSmoother>> FixedLagSmoother::Create(
    StreamLayout layout, const FixedLagOptions& o) {
  RETURN_IF_ERROR(ValidateOptions(o.smoothing));
  if (o.smoothing.method != Method::kExact) {
    return OptionError("method", "fixed-lag streams use the exact method");
  }
  // The robust scale and the gap split judge the whole track; a window is too little of it.
  if (o.smoothing.robust_loss && *o.smoothing.robust_loss != RobustLoss::kNone) {
    return OptionError("robust_loss", "batch only; live streams use least squares");
  }
  if (o.smoothing.max_gap_seconds) {
    return OptionError("max_gap_seconds", "batch only");
  }
  if (o.smoothing.position_resolution || o.smoothing.orientation_resolution) {
    return OptionError(o.smoothing.position_resolution ? "position_resolution"
                                                       : "orientation_resolution",
                       "batch only (it bounds the robust loss's noise scale)");
  }
  if (!(std::isfinite(o.lag_seconds) && o.lag_seconds >= 0)) {
    return OptionError("lag_seconds", absl::StrCat("must be finite and >= 0, got ", o.lag_seconds));
  }
  if (o.lag_frames < 0) {
    return OptionError("lag_frames", absl::StrCat("must be >= 0, got ", o.lag_frames));
  }
  if (!(std::isfinite(o.window_seconds) && o.window_seconds >= 0) ||
      (o.window_seconds > 0 && o.window_seconds < o.lag_seconds)) {
    return OptionError("window_seconds",
                       absl::StrCat("must be 0 (no bound) or at least the lag (", o.lag_seconds,
                                    " s), got ", o.window_seconds));
  }
  if (o.max_pending_frames < 1) {
    return OptionError("max_pending_frames",
                       absl::StrCat("must be >= 1, got ", o.max_pending_frames));
  }
  if (!layout.position && !layout.orientation) {
    return absl::InvalidArgumentError("track has neither position nor orientation values");
  }
  return std::unique_ptr<FixedLagSmoother>(new FixedLagSmoother(layout, o));
}

FixedLagSmoother::FixedLagSmoother(StreamLayout layout, const FixedLagOptions& options)
    : StreamSmoother(layout, options.invalid_as_missing), options_(options) {
  if (options.smoothing.automatic)
    live_ = std::make_unique<LiveStrength>(layout, options.smoothing);
}

absl::Status FixedLagSmoother::Accept(const StreamFrame& frame, double instant,
                                      std::vector<StreamFrame>& out) {
  if (frame.weight > 0) observed_ = true;
  if (live_) live_->Observe(frame, instant);
  const bool any_out = emitted_instants_ > 0 || !boundary_.empty();
  if (frames_.size() == emitted_frames_ && any_out && instant == last_out_.time) {
    // Another measurement of an instant already out: it gets that value (never revised).
    EmitAs(frame, last_out_.p, last_out_.q, out);
    return absl::OkStatus();
  }
  frames_.push_back(frame);
  if (instants_.empty() || instant > instants_.back().time) {
    instants_.push_back(Instant{instant, 1, {}, {1, 0, 0, 0}});
  } else {
    ++instants_.back().frames;
  }
  solved_ = false;
  return absl::OkStatus();
}

absl::Status FixedLagSmoother::EndArrival(std::vector<StreamFrame>& out) {
  if (live_) {
    absl::StatusOr<std::optional<LiveChoice>> choice = live_->Poll();
    if (!choice.ok()) return choice.status();
    if (choice->has_value()) {
      RETURN_IF_ERROR(Apply(**choice));
    }
  }
  if (solved_ || instants_.size() == emitted_instants_) return absl::OkStatus();
  // Until the first frame is due nothing would come out, so the solves start then.
  if (alpha_.has_value() || EmissionDue()) {  // alpha and beta are resolved together
    RETURN_IF_ERROR(Solve());
  }
  while (EmissionDue()) EmitFront(out);
  return absl::OkStatus();
}

absl::Status FixedLagSmoother::Drain(std::vector<StreamFrame>& out) {
  if (live_) live_->Abandon();
  if (instants_.size() == emitted_instants_) return absl::OkStatus();
  if (!solved_) {
    RETURN_IF_ERROR(Solve());
  }
  while (instants_.size() > emitted_instants_) EmitFront(out);
  return absl::OkStatus();
}

size_t FixedLagSmoother::PastInstants(double alpha, double beta, double h) const {
  double cutoff = std::numeric_limits<double>::infinity();
  if (layout().position) cutoff = std::min(cutoff, CutoffFromWeight(alpha, h));
  if (layout().orientation) cutoff = std::min(cutoff, CutoffFromWeight(beta, h));
  const double lag = std::max(options_.lag_seconds, options_.lag_frames * h);
  const double past = kFreeSpanPeriods / cutoff - lag;
  if (!(past > 0) || !(h > 0)) return 0;
  // A weight stiff enough to have no cutoff above 0 makes past infinite: the bound, not a cast.
  const double instants = std::ceil(past / h);
  return instants < kMaxPastInstants ? static_cast<size_t>(instants) : kMaxPastInstants;
}

bool FixedLagSmoother::EmissionDue() const {
  if (instants_.size() == emitted_instants_) return false;
  const Instant& first = instants_[emitted_instants_];
  const double span = instants_.back().time - first.time;
  const size_t unsent = frames_.size() - emitted_frames_;
  const int64_t after = static_cast<int64_t>(unsent) - first.frames;
  const bool forced =
      (options_.window_seconds > 0 && span > options_.window_seconds + kStreamTimeSlack) ||
      unsent > static_cast<size_t>(options_.max_pending_frames);
  const bool lagged =
      span >= options_.lag_seconds - kStreamTimeSlack && after >= options_.lag_frames;
  // Nothing observed yet means nothing to estimate from: wait for data unless forced.
  return forced || (lagged && observed_);
}

absl::Status FixedLagSmoother::ResolveWeights(double median_step) {
  const SmoothingOptions& o = options_.smoothing;
  absl::StatusOr<double> alpha =
      ResolveSmoothingWeight(o.alpha, o.position_cutoff_hz, median_step, "position_cutoff_hz");
  if (!alpha.ok()) return alpha.status();
  absl::StatusOr<double> beta =
      ResolveSmoothingWeight(o.beta, o.orientation_cutoff_hz, median_step, "orientation_cutoff_hz");
  if (!beta.ok()) return beta.status();
  RETURN_IF_ERROR(CheckStrength(*alpha, median_step, 1.0,
                                o.alpha                ? "alpha"
                                : o.position_cutoff_hz ? "position_cutoff_hz"
                                                       : "weight"));
  RETURN_IF_ERROR(CheckStrength(*beta, median_step, 1.0,
                                o.beta                    ? "beta"
                                : o.orientation_cutoff_hz ? "orientation_cutoff_hz"
                                                          : "weight"));
  alpha_ = *alpha;
  beta_ = *beta;
  past_instants_ = PastInstants(*alpha_, *beta_, median_step);
  return absl::OkStatus();
}

absl::Status FixedLagSmoother::Apply(const LiveChoice& choice) {
  if (!alpha_) {
    RETURN_IF_ERROR(ResolveWeights(choice.median_step));
  }
  if (choice.alpha) alpha_ = *choice.alpha;
  if (choice.beta) beta_ = *choice.beta;
  past_instants_ = PastInstants(*alpha_, *beta_, choice.median_step);
  ++tunings_;
  solved_ = false;  // the window is solved again with the new weights
  return absl::OkStatus();
}

struct FixedLagSmoother::Window {
  std::vector<double> time, weight, position, orientation;
};

// Each free frame is smoothed at its instant's time (its own, or the previous one for an
// invalid time taken as missing). Boundary instants enter as observed data equal to their
// values; being fixed, their distance term is a constant and only their coupling through E
// matters.
FixedLagSmoother::Window FixedLagSmoother::BuildWindow() const {
  const size_t b = boundary_.size();
  const size_t n = b + frames_.size();
  Window w;
  w.time.resize(n);
  w.weight.resize(n);
  if (layout().position) w.position.resize(3 * n);
  if (layout().orientation) w.orientation.resize(4 * n);
  for (size_t i = 0, k = b; i < instants_.size(); ++i) {
    for (int f = 0; f < instants_[i].frames; ++f) w.time[k++] = instants_[i].time;
  }
  for (size_t k = 0; k < n; ++k) {
    const bool held = k < b;
    if (held) w.time[k] = boundary_[k].time;
    w.weight[k] = held ? 1.0 : frames_[k - b].weight;
    if (layout().position) {
      std::copy_n(held ? boundary_[k].p.data() : frames_[k - b].position.data(), 3,
                  &w.position[3 * k]);
    }
    if (layout().orientation) {
      std::copy_n(held ? boundary_[k].q.data() : frames_[k - b].orientation.data(), 4,
                  &w.orientation[4 * k]);
    }
  }
  return w;
}

namespace {

// Per-instant start values: the initial guess where something was observed, else the frames
// as they came (nothing observed anywhere: they come out as they went in).
template <typename Problem, typename Guess>
std::vector<double> StartValues(const Problem& problem, int dim, bool seen,
                                absl::Span<const double> data, Guess guess) {
  const Timeline& tl = *problem.timeline;
  std::vector<double> x(dim * tl.size());
  if (seen) {
    guess(problem, absl::MakeSpan(x));
  } else {
    for (int64_t j = 0; j < tl.size(); ++j) {
      std::copy_n(&data[dim * tl.FrameBegin(j)], dim, &x[dim * j]);
    }
  }
  return x;
}

}  // namespace

absl::Status FixedLagSmoother::Solve() {
  const auto start = std::chrono::steady_clock::now();
  int iterations = 0;
  const size_t b = boundary_.size();
  const Window w = BuildWindow();
  const Timeline tl(w.time);
  const int64_t m = tl.size();
  std::vector<uint8_t> fixed(m, 0);
  std::fill_n(fixed.begin(), b, 1);
  const std::vector<uint8_t> observed = ObservedInstants(tl, w.weight);
  const int64_t seen = std::count(observed.begin(), observed.end(), 1);
  if (m >= 3 && !alpha_) RETURN_IF_ERROR(ResolveWeights(tl.MedianStep()));
  // As in batch: with missing instants two observed (or fixed) ones are needed to fill them.
  const bool solvable = alpha_.has_value() && m >= 3 && (seen >= 2 || (seen == 1 && seen == m));
  SolverControl control;
  control.tolerance =
      options_.smoothing.tolerance > 0 ? options_.smoothing.tolerance : kDefaultTolerance;
  control.max_iterations = options_.smoothing.max_iterations > 0 ? options_.smoothing.max_iterations
                                                                 : kDefaultExactIterations;
  control.cancelled = options_.smoothing.cancelled;

  if (layout().position) {
    const PositionProblem problem{&tl, w.position, w.weight, alpha_.value_or(0)};
    std::vector<double> x = StartValues(problem, 3, seen > 0, w.position, InitialPositions);
    if (solvable) {
      RETURN_IF_ERROR(
          FairPositionInstants(problem, fixed, Method::kExact, control, absl::MakeSpan(x))
              .status());
    }
    for (size_t i = 0; i < instants_.size(); ++i) {
      std::copy_n(&x[3 * (b + i)], 3, instants_[i].p.data());
    }
  }
  if (layout().orientation) {
    const OrientationProblem problem{&tl, w.orientation, w.weight, beta_.value_or(0)};
    std::vector<double> x = StartValues(problem, 4, seen > 0, w.orientation, InitialOrientations);
    // Warm start: the instants solved before start where the last solve left them. Its
    // gradient is then already near zero on clean data, where the solver's rounding floor
    // (solver_report.h) is what stops it.
    for (size_t i = 0; i < warm_instants_ && i < instants_.size(); ++i) {
      std::copy_n(instants_[i].q.data(), 4, &x[4 * (b + i)]);
    }
    if (solvable) {
      ASSIGN_OR_RETURN(
          const SolverReport r,
          FairOrientationInstants(problem, fixed, Method::kExact, control, absl::MakeSpan(x)));
      iterations = r.iterations;
    }
    for (size_t i = 0; i < instants_.size(); ++i) {
      std::copy_n(&x[4 * (b + i)], 4, instants_[i].q.data());
    }
  }
  warm_instants_ = solvable ? instants_.size() : 0;
  solved_ = true;
  RecordSolve(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              iterations);
  return absl::OkStatus();
}

void FixedLagSmoother::EmitAs(const StreamFrame& in, const std::array<double, 3>& p,
                              std::array<double, 4> q, std::vector<StreamFrame>& out) {
  StreamFrame f = in;
  if (layout().position) f.position = p;
  if (layout().orientation) {
    SignOutput(options_.smoothing.output_sign, in.weight > 0 ? in.orientation.data() : nullptr,
               last_out_q_ ? last_out_q_->data() : nullptr, q.data());
    f.orientation = q;
    last_out_q_ = q;
  }
  out.push_back(f);
}

void FixedLagSmoother::EmitFront(std::vector<StreamFrame>& out) {
  const Instant& first = instants_[emitted_instants_];
  for (int k = 0; k < first.frames; ++k) {
    EmitAs(frames_[emitted_frames_ + k], first.p, first.q, out);
  }
  last_out_ = Held{first.time, first.p, first.q};
  emitted_frames_ += first.frames;
  ++emitted_instants_;
  // The oldest emitted instant beyond the free past becomes a fixed boundary instant, with its
  // latest solution.
  while (emitted_instants_ > past_instants_) {
    const Instant oldest = instants_.front();
    boundary_.push_back(Held{oldest.time, oldest.p, oldest.q});
    if (boundary_.size() > kBoundaryInstants) boundary_.erase(boundary_.begin());
    frames_.erase(frames_.begin(), frames_.begin() + oldest.frames);
    instants_.erase(instants_.begin());
    emitted_frames_ -= oldest.frames;
    --emitted_instants_;
    if (warm_instants_ > 0) --warm_instants_;
  }
}

}  // namespace posefair
