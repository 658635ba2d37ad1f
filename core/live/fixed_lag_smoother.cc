// The pending instants over the two recursions (core/live/internal/*_recursion.h), with the
// batch's own initial guess where the objective has no optimum yet.
#include "core/live/fixed_lag_smoother.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/batch/internal/gaps.h"
#include "core/batch/internal/initial_guess.h"
#include "core/batch/internal/robust_loss.h"
#include "core/batch/internal/sign.h"
#include "core/batch/internal/smoothing_weight.h"
#include "core/batch/internal/validation.h"
#include "core/batch/smoother.h"
#include "core/live/internal/orientation_recursion.h"
#include "core/live/internal/position_recursion.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/internal/timeline.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

// The preparation polls its `cancelled` every this many frames fed (and between its solves).
constexpr size_t kPreparedPollFrames = 512;

absl::Status OptionError(const char* name, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("option ", name, ": ", what));
}

}  // namespace

// The recursions of the curves that have a positive weight, counting instants from `base` (the
// first instant they were given).
struct FixedLagSmoother::Recursions {
  // At weights alpha and beta; a zero weight has no recursion (each instant is its own data).
  Recursions(StreamLayout layout, int64_t base, double alpha, double beta, double median_step)
      : base(base) {
    if (layout.position && alpha > 0) position.emplace(alpha);
    if (layout.orientation && beta > 0) {
      orientation.emplace(beta, RelinearizationRuleFor(beta, median_step));
    }
  }
  // The next kept frame, in arrival order. A new instant's orientation is linearised at the
  // estimate `guide` (recursions at other weights) has there, if any: a long run of instants
  // fed at once would otherwise start on one extrapolated geodesic.
  void Feed(const Kept& k, const Recursions* guide = nullptr) {
    if (!first_frame) first_frame = k.index;
    const int64_t local = k.instant - base;
    if (position) {
      if (local == position->size()) position->AddInstant(k.frame.time);
      position->AddFrame(k.position_weight, k.frame.position);
    }
    if (orientation) {
      if (local == orientation->size()) {
        const std::optional<Quat> start =
            guide && guide->orientation ? guide->orientation->EstimateAt(k.instant - guide->base)
                                        : std::nullopt;
        orientation->AddInstant(k.frame.time, start ? &*start : nullptr);
      }
      orientation->AddFrame(k.orientation_weight, k.frame.orientation);
    }
  }

  int64_t base = 0;
  std::optional<int64_t> first_frame;  // the index of the first frame fed
  std::optional<PositionRecursion> position;
  std::optional<OrientationRecursion> orientation;
};

// Recursions at a choice's weights, built on its thread (Prepare) from the frames kept as the
// choice started.
struct FixedLagSmoother::Prepared {
  int64_t kept_end = 0;  // frames pushed as the choice started
  int64_t splits = 0;    // splits_ then
  // The weights the recursions are at: the choice's, or those in use where it has none.
  double alpha = 0, beta = 0, median_step = 0;
  std::unique_ptr<Recursions> recursions;
};

absl::StatusOr<std::unique_ptr<FixedLagSmoother>> FixedLagSmoother::Create(
    StreamLayout layout, const FixedLagOptions& o) {
  RETURN_IF_ERROR(ValidateOptions(o.smoothing));
  if (o.smoothing.method != Method::kExact) {
    return OptionError("method", "fixed-lag streams use the exact method");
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
  const SmoothingOptions& o = options.smoothing;
  const bool named = NamesAWeight(o);
  // No weight named: the lag-aware automatic strength (the default cutoff until its first
  // choice), as `automatic` asks explicitly, and Huber as in batch.
  const bool chosen = o.automatic || !named;
  if (chosen) {
    live_ = std::make_unique<LiveStrength>(layout, o, options.lag_seconds,
                                           [this] { return Prepare(); });
  }
  robust_ = o.robust_loss.value_or(chosen ? RobustLoss::kHuber : RobustLoss::kNone);
}

FixedLagSmoother::~FixedLagSmoother() = default;

absl::Status FixedLagSmoother::Accept(const StreamFrame& frame, double instant,
                                      std::vector<StreamFrame>& out) {
  const bool observed = frame.weight > 0;
  if (observed && EndsATrackingLoss(instant)) Split(frame, instant, out);
  if (live_) live_->Observe(frame, instant);
  if (instant_count_ == 0) first_time_ = instant;
  const bool already_out = instants_.empty() && last_out_ && instant == last_out_->time;
  if (!already_out) {
    const bool new_instant =
        instant_count_ == 0 ||
        instant > (instants_.empty() ? last_out_->time : instants_.back().time);
    if (new_instant) {
      instants_.push_back(Instant{instant, instant_count_++, 1, observed});
    } else {
      ++instants_.back().frames;
      instants_.back().observed = instants_.back().observed || observed;
    }
  }
  if (observed) last_observed_time_ = instant;
  const Kept kept = Weigh(frame, instant);  // of the newest instant, instant_count_ - 1
  if (already_out) {
    // Another measurement of an instant already out: it gets that value (never revised), and
    // its data counts for the instants still to come.
    EmitAs(frame, last_out_->p, last_out_->q, out);
    if (observed) last_observed_out_ = last_out_;
    history_.push_back(kept);
  } else {
    pending_.push_back(Pending{frame, kept});
  }
  if (recursions_) recursions_->Feed(kept);
  return absl::OkStatus();
}

FixedLagSmoother::Kept FixedLagSmoother::Weigh(const StreamFrame& frame, double instant) {
  Kept k{instant_count_ - 1, frame, frame.weight, frame.weight, counters().frames_in - 1};
  k.frame.time = instant;
  const bool rejected =
      robust_ != RobustLoss::kNone && frame.weight > 0 && recursions_ && Gate(frame, instant, k);
  if (options_.weighed) {
    options_.weighed(
        {counters().frames_in - 1, k.position_weight, k.orientation_weight, rejected});
  }
  return k;
}

void FixedLagSmoother::RefreshPrediction() {
  Recursions& r = *recursions_;
  std::array<double, 8> newest;
  if (r.position && r.position->size() - r.position->first() >= 2) {
    r.position->Solve(r.position->size() - 2, absl::MakeSpan(newest.data(), 6));
  }
  if (r.orientation && r.orientation->size() - r.orientation->first() >= 2) {
    r.orientation->Solve(r.orientation->size() - 2, absl::MakeSpan(newest.data(), 8));
  }
  solved_instants_ = instant_count_;
}

bool FixedLagSmoother::Gate(const StreamFrame& frame, double instant, Kept& k) {
  if (instant_count_ - solved_instants_ > kRobustRefreshInstants) RefreshPrediction();
  const Recursions& r = *recursions_;
  bool outlier = false;
  std::array<double, 3> p;
  if (r.position && r.position->Predict(instant, p)) {
    const Vec3 residual(frame.position[0] - p[0], frame.position[1] - p[1],
                        frame.position[2] - p[2]);
    const double factor = CurveFactor(robust_position_, residual, instant);
    k.position_weight *= factor;
    outlier = outlier || factor < 0.5;
  }
  Quat q;
  if (r.orientation && r.orientation->Predict(instant, q)) {
    const Vec3 residual = Log(q.conjugate() * LoadQuat(frame.orientation.data()).normalized());
    const double factor = CurveFactor(robust_orientation_, residual, instant);
    k.orientation_weight *= factor;
    outlier = outlier || factor < 0.5;
  }
  if (outlier) RecordRejected();
  if (++frames_weighed_ % kRobustRescaleEvery == 0) {
    for (RobustCurve* c : {&robust_position_, &robust_orientation_}) {
      if (c->residuals.size() < kRobustMinResiduals) continue;
      std::vector<double> recent;
      recent.reserve(3 * c->residuals.size());
      for (const Vec3& r : c->residuals) recent.insert(recent.end(), r.data(), r.data() + 3);
      c->sigma = RobustScale(recent, {}, 0);
    }
  }
  return outlier;
}

double FixedLagSmoother::CurveFactor(RobustCurve& curve, const Vec3& residual, double instant) {
  curve.residuals.push_back(residual);
  if (curve.residuals.size() > kRobustHistory) curve.residuals.pop_front();
  const double factor = RobustFactor(robust_, residual.norm(), curve.sigma);
  const bool inside = factor >= 0.5;
  if (curve.open) {
    // Open until kGateRunFrames frames in a row are inside again: while the estimate settles
    // on the moved data, the prediction overshoots it.
    curve.run = inside ? curve.run + 1 : 0;
    if (curve.run >= kGateRunFrames) curve.ShutGate();
    return 1.0;
  }
  if (inside) {
    curve.run = 0;
    return factor;
  }
  if (curve.run++ == 0) curve.run_begin = instant;
  if (curve.run > kGateRunFrames && instant - curve.run_begin >= kGateRunSeconds) {
    curve.open = true;
    curve.run = 0;
    return 1.0;
  }
  return factor;
}

absl::Status FixedLagSmoother::EndArrival(std::vector<StreamFrame>& out) {
  if (live_) {
    absl::StatusOr<std::optional<LiveChoice>> choice = live_->Poll();
    if (!choice.ok()) return choice.status();
    if (choice->has_value()) {
      RETURN_IF_ERROR(Apply(**choice));
    }
  }
  if (instants_.empty()) return absl::OkStatus();
  // Three instants give the first step median (and the first energy term).
  if (!alpha_ && instant_count_ >= 3) {
    std::vector<double> times;
    for (const Kept& k : history_) {
      if (times.empty() || k.frame.time > times.back()) times.push_back(k.frame.time);
    }
    for (const Instant& i : instants_) times.push_back(i.time);
    RETURN_IF_ERROR(ResolveWeights(Timeline(times).MedianStep()));
    Rebuild();
  }
  EmitDue(out, /*all=*/false);
  return absl::OkStatus();
}

absl::Status FixedLagSmoother::Drain(std::vector<StreamFrame>& out) {
  if (live_) live_->Abandon();
  EmitDue(out, /*all=*/true);
  return absl::OkStatus();
}

bool FixedLagSmoother::Due(size_t k, size_t frames_before) const {
  const Instant& first = instants_[k];
  const double span = instants_.back().time - first.time;
  const size_t unsent = pending_.size() - frames_before;
  const int64_t after = static_cast<int64_t>(unsent) - first.frames;
  const bool forced =
      (options_.window_seconds > 0 && span > options_.window_seconds + kStreamTimeSlack) ||
      unsent > static_cast<size_t>(options_.max_pending_frames);
  const bool lagged =
      span >= options_.lag_seconds - kStreamTimeSlack && after >= options_.lag_frames;
  // Nothing observed yet means nothing to estimate from: wait for data unless forced.
  return forced || (lagged && last_observed_time_);
}

size_t FixedLagSmoother::DueCount() const {
  size_t count = 0, frames_before = 0;
  while (count < instants_.size() && Due(count, frames_before)) {
    frames_before += instants_[count].frames;
    ++count;
  }
  return count;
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
  median_step_ = median_step;
  return absl::OkStatus();
}

absl::Status FixedLagSmoother::Apply(const LiveChoice& choice) {
  if (!alpha_) {
    RETURN_IF_ERROR(ResolveWeights(choice.median_step));
  }
  if (choice.alpha) alpha_ = *choice.alpha;
  if (choice.beta) beta_ = *choice.beta;
  median_step_ = choice.median_step;
  ++tunings_;
  const std::shared_ptr<Prepared> prepared = std::static_pointer_cast<Prepared>(choice.prepared);
  if (!prepared || !TakePrepared(*prepared)) Rebuild();
  return absl::OkStatus();
}

ChoicePreparation FixedLagSmoother::Prepare() const {
  if (!alpha_ || !recursions_) return nullptr;
  auto kept = std::make_shared<std::vector<Kept>>();
  kept->reserve(history_.size() + pending_.size());
  kept->assign(history_.begin(), history_.end());
  for (const Pending& f : pending_) kept->push_back(f.kept);
  const int64_t base = OldestKeptInstant();
  // The oldest pending instant (or the next), counted from base.
  const int64_t pending = (instants_.empty() ? instant_count_ : instants_.front().index) - base;
  // As Rebuild leaves them, and solved once from the oldest pending instant: the first solve
  // after a rebuild refactors every row. Where the choice has no weight, the one in use stays.
  return [kept = std::shared_ptr<const std::vector<Kept>>(std::move(kept)), base, pending,
          kept_end = counters().frames_in, splits = splits_, alpha = *alpha_, beta = *beta_,
          layout = layout()](const LiveChoice& choice,
                             const std::function<bool()>& cancelled) -> std::shared_ptr<void> {
    const auto stop = [&cancelled] { return cancelled && cancelled(); };
    auto p = std::make_shared<Prepared>();
    p->kept_end = kept_end;
    p->splits = splits;
    p->alpha = choice.alpha.value_or(alpha);
    p->beta = choice.beta.value_or(beta);
    p->median_step = choice.median_step;
    auto r = std::make_unique<Recursions>(layout, base, p->alpha, p->beta, p->median_step);
    for (size_t k = 0; k < kept->size(); ++k) {
      if (k % kPreparedPollFrames == 0 && stop()) return nullptr;
      r->Feed((*kept)[k]);
    }
    std::array<double, 4> unused;
    if (r->position && pending < r->position->size()) {
      r->position->Solve(pending, absl::MakeSpan(unused.data(), 0));
    }
    if (stop()) return nullptr;
    if (r->orientation && r->orientation->StartAtOptimum(cancelled) && !stop() &&
        pending < r->orientation->size()) {
      r->orientation->Solve(pending, absl::MakeSpan(unused.data(), 0));
    }
    if (stop()) return nullptr;
    p->recursions = std::move(r);
    return p;
  };
}

bool FixedLagSmoother::TakePrepared(Prepared& p) {
  const int64_t since = counters().frames_in - p.kept_end;
  const int64_t held = static_cast<int64_t>(history_.size() + pending_.size());
  if (!p.recursions || p.splits != splits_ || since > held || p.alpha != *alpha_ ||
      p.beta != *beta_ || p.median_step != median_step_) {
    return false;
  }
  const std::unique_ptr<Recursions> guide = std::move(recursions_);
  recursions_ = std::move(p.recursions);
  const int64_t in_history = static_cast<int64_t>(history_.size());
  for (int64_t i = held - since; i < held; ++i) {
    recursions_->Feed(i < in_history ? history_[static_cast<size_t>(i)]
                                     : pending_[static_cast<size_t>(i - in_history)].kept,
                      guide.get());
  }
  return true;
}

int64_t FixedLagSmoother::OldestKeptInstant() const {
  if (!history_.empty()) return history_.front().instant;
  return instants_.empty() ? instant_count_ : instants_.front().index;
}

void FixedLagSmoother::Rebuild() {
  recursions_ =
      std::make_unique<Recursions>(layout(), OldestKeptInstant(), *alpha_, *beta_, median_step_);
  for (const Kept& k : history_) recursions_->Feed(k);
  for (const Pending& f : pending_) recursions_->Feed(f.kept);
  if (recursions_->orientation) recursions_->orientation->StartAtOptimum();
}

int64_t FixedLagSmoother::estimated_from_frame() const {
  if (!recursions_) return 0;
  return recursions_->first_frame.value_or(counters().frames_in);
}

namespace {

// The batch's initial guess (initial_guess.h) of the kept and pending frames (at their
// instants' times): what a batch solve returns where the objective has no optimum yet (or a
// zero weight). Values of the first `count` of the last `pending` instants go to out.
template <typename Problem, typename Guess>
void GuessFirstPending(const std::vector<double>& time, const std::vector<double>& weight,
                       const std::vector<double>& data, int dim, Guess guess, size_t pending,
                       size_t count, double* out) {
  const Timeline tl(time);
  const Problem problem{&tl, data, weight, 0.0};
  std::vector<double> x(dim * tl.size());
  guess(problem, absl::MakeSpan(x));
  const auto first = x.end() - dim * pending;
  std::copy(first, first + dim * count, out);
}

}  // namespace

void FixedLagSmoother::Estimate(size_t count, std::vector<double>& p, std::vector<double>& q) {
  const auto start = std::chrono::steady_clock::now();
  const int64_t from = instants_.front().index;
  p.assign(3 * count, 0);
  q.assign(4 * count, 0);
  bool p_done = !layout().position, q_done = !layout().orientation;
  int passes = 0;
  if (recursions_) {
    Recursions& r = *recursions_;
    solved_instants_ = instant_count_;
    if (r.position) p_done = r.position->Solve(from - r.base, absl::MakeSpan(p));
    if (r.orientation) {
      q_done = r.orientation->Solve(from - r.base, absl::MakeSpan(q));
      passes = r.orientation->last_passes();
    }
  }
  if (!p_done || !q_done) {
    std::vector<double> time, weight, pos, ori;
    auto add = [&](const Kept& k) {
      const StreamFrame& f = k.frame;
      time.push_back(f.time);
      weight.push_back(f.weight);
      pos.insert(pos.end(), f.position.begin(), f.position.end());
      ori.insert(ori.end(), f.orientation.begin(), f.orientation.end());
    };
    for (const Kept& k : history_) add(k);
    for (const Pending& f : pending_) add(f.kept);
    if (!p_done) {
      GuessFirstPending<PositionProblem>(time, weight, pos, 3, InitialPositions, instants_.size(),
                                         count, p.data());
    }
    if (!q_done) {
      GuessFirstPending<OrientationProblem>(time, weight, ori, 4, InitialOrientations,
                                            instants_.size(), count, q.data());
    }
  }
  RecordSolve(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              passes);
}

std::optional<double> FixedLagSmoother::MaxGapNow() const {
  if (!options_.smoothing.max_gap_seconds && !alpha_) return std::nullopt;
  return MaxGap(options_.smoothing, median_step_);
}

bool FixedLagSmoother::EndsATrackingLoss(double instant) const {
  const std::optional<double> gap = MaxGapNow();
  // A frame at an instant already out joins it; the stream's first frame ends no loss.
  if (!gap || instant_count_ == 0 || (instants_.empty() && instant <= last_out_->time)) {
    return false;
  }
  return instant - last_observed_time_.value_or(first_time_) > *gap;
}

void FixedLagSmoother::Split(const StreamFrame& frame, double instant,
                             std::vector<StreamFrame>& out) {
  size_t before = 0;  // the instants before this one (its own may hold missing frames)
  while (before < instants_.size() && instants_[before].time < instant) ++before;
  EmitFront(before, &frame, out);
  RecordTrackingLoss();
  ++splits_;
  robust_position_.ShutGate();
  robust_orientation_.ShutGate();
  history_.clear();
  last_observed_out_.reset();  // the new frame is the newest observed instant (Accept)
  if (alpha_) Rebuild();  // from the frames at this instant, if any
  solved_instants_ = instant_count_;
}

void FixedLagSmoother::HoldAcrossLoss(size_t count, const StreamFrame* next,
                                      std::vector<double>& p, std::vector<double>& q) const {
  const std::optional<double> gap = MaxGapNow();
  const std::optional<double> last = last_observed_time_;
  if (!next && !(gap && last && instants_.back().time - *last > *gap)) return;
  // The value the loss's first half takes: the newest observed instant's, pending or out.
  std::optional<size_t> source;
  for (size_t k = 0; k < count; ++k) {
    if (instants_[k].observed) source = k;
  }
  for (size_t k = 0; k < count; ++k) {
    const double t = instants_[k].time;
    if (last && t <= *last) continue;
    const bool to_next = next && (!last || t - *last > next->time - t);
    double* pk = &p[3 * k];
    double* qk = &q[4 * k];
    if (to_next) {
      std::copy_n(next->position.data(), 3, pk);
      StoreQuat(LoadQuat(next->orientation.data()).normalized(), qk);
    } else if (source) {
      std::copy_n(&p[3 * *source], 3, pk);
      std::copy_n(&q[4 * *source], 4, qk);
    } else if (last_observed_out_) {
      std::copy_n(last_observed_out_->p.data(), 3, pk);
      std::copy_n(last_observed_out_->q.data(), 4, qk);
    }
  }
}

void FixedLagSmoother::EmitDue(std::vector<StreamFrame>& out, bool all) {
  EmitFront(all ? instants_.size() : DueCount(), nullptr, out);
}

void FixedLagSmoother::EmitFront(size_t count, const StreamFrame* next,
                                 std::vector<StreamFrame>& out) {
  if (count == 0) return;
  // Nothing observed yet (a flush, or the pending bound): no value to give them, so they come
  // out as they went in, as the 1-euro filter's do.
  const bool as_sent = !last_observed_time_ && !next;
  std::vector<double> p, q;
  if (!last_observed_time_) {  // as sent, or (a loss from the start) the new frame's values
    p.assign(3 * count, 0);
    q.assign(4 * count, 0);
  } else {
    Estimate(count, p, q);
  }
  HoldAcrossLoss(count, next, p, q);
  for (size_t done = 0; done < count; ++done) {
    const Instant i = instants_.front();
    std::array<double, 3> pi{};
    std::array<double, 4> qi{1, 0, 0, 0};
    std::copy_n(&p[3 * done], 3, pi.data());
    std::copy_n(&q[4 * done], 4, qi.data());
    for (int c = 0; c < i.frames; ++c) {
      const StreamFrame& pushed = pending_[c].pushed;
      if (as_sent) {
        out.push_back(pushed);
        pi = pushed.position;
        qi = pushed.orientation;
      } else {
        EmitAs(pushed, pi, qi, out);
      }
      history_.push_back(pending_[c].kept);
    }
    last_out_ = LastOut{i.time, pi, qi};
    if (i.observed) last_observed_out_ = last_out_;
    instants_.pop_front();
    pending_.erase(pending_.begin(), pending_.begin() + i.frames);
  }
  while (!history_.empty() && history_.back().instant - history_.front().instant >= kRebuildInstants) {
    history_.pop_front();
  }
  if (recursions_) {
    const int64_t from = (instants_.empty() ? instant_count_ - 1 : instants_.front().index) -
                         recursions_->base;
    if (recursions_->position) recursions_->position->Retain(from);
    if (recursions_->orientation) recursions_->orientation->Retain(from);
  }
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

}  // namespace posefair
