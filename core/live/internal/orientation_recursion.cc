// Rows come from the batch objective's sweep (orientation_objective.h) over the instants that
// changed, factored on the spot as the batch solver does; solves relinearise until no checked
// delta exceeds the threshold.
#include "core/live/internal/orientation_recursion.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "absl/functional/function_ref.h"
#include "core/batch/internal/orientation_fairing.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {
namespace {

// On the relinearisation rule (RelinearizationRule). Exact rows converge quadratically: an
// instant left with a delta d is off by about 7 d^2 on its own. On the tests' hardest case (1 Hz
// cutoff at 128 Hz, 1 rad/s turns, a gap) the worst seen without the seam was 8e-8 rad from the
// batch optimum at a threshold of 1e-4, 2.8e-7 at 2e-4 and 8.4e-7 at 3e-4; with it the tests
// stay at 2.6e-7 with a cap of up to 5e-4, and fail without one (4 and 12 Hz there would get
// 2.5e-3 and 7.5e-3). The cap of 2e-4 is a margin: at 1 kHz and 6 Hz (0.08 cutoff h = 4.8e-4
// uncapped) it costs ~50% more rows (27% more time) and keeps the error at 1.6e-8 to 4.7e-8
// rad on 0.6 to 5 rad/s turns instead of 1.8e-7 to 3.9e-7. Gauss-Newton rows converge
// linearly, off by ~0.04 d: 2.9e-7 at 1e-5 when every row was one.
// The errors add up over the instants the smoother averages. On a head-like 1 kHz motion (0.6
// rad/s turns, 0.5 degree noise, 0.1 s lag), worst of 400 solves against the batch optimum, a
// fixed 2e-4 rad left 1.1e-8 at 12 Hz, 3.8e-8 at 6 Hz, 3.4e-7 at 3 Hz, 9.4e-7 at 2 Hz and
// 1.9e-5 at 1 Hz; the error grew as the threshold^3 and fell with the cutoff per step. The seam
// cut it further at no cost (2 Hz: 6.4e-7 -> 3e-8 with a 2e-5 seam, and 133 -> 131 rows an
// arrival: a run moved at once is not moved again piecemeal). With the rule: 1.6e-8 at 6 Hz,
// 1.2e-7 at 3 Hz, 1.3e-7 at 2 Hz, 2.2e-7 at 1 Hz, at 22, 34, 50 and 131 us a frame (the fixed
// threshold: 22, 33, 51 and 157).

// Relinearisation passes per solve at most, and rows refactored per solve beyond which no new
// pass starts (the work bound of one arrival: ~1 ms). A few passes are the rule once the
// stream runs; the first solves start far from the optimum and take more.
constexpr int kMaxPasses = 50;
constexpr int64_t kMaxRefactoredRows = 4096;
// Marquardt's lambda for a step beyond kMaxStepRadians (DampStep): from kStepDampingStart up by
// kStepDampingGrowth, at most kStepDampingMax.
constexpr double kStepDampingStart = 1e-3;
constexpr double kStepDampingGrowth = 10;
constexpr double kStepDampingMax = 1e8;
// Rows kept before the oldest that may be refactored: its factor needs two, its rows' sweep
// two more.
constexpr int64_t kKeptRows = 4;

// Factors the rows the sweep hands over, from instant `from` on (global indices; the sweep
// starts two instants earlier so that those rows see all their energy terms).
class RowFactorer : public OrientationRowSink {
 public:
  RowFactorer(int64_t sweep_begin, int64_t from, int64_t first, OrientationRows rows,
              double damping, absl::FunctionRef<BlockBandRow*(int64_t)> factor,
              absl::FunctionRef<Vec3*(int64_t)> y)
      : sweep_begin_(sweep_begin),
        from_(from),
        first_(first),
        rows_(rows),
        damping_(damping),
        factor_(factor),
        y_(y) {}

  void Row(int64_t jj, const Vec3& grad, BlockBandRow& row) override {
    const int64_t j = sweep_begin_ + jj;
    if (j < from_ || failed_) return;
    BlockBandRow* f = factor_(j);
    BlockBandRow* p1 = j - 1 >= first_ ? factor_(j - 1) : nullptr;
    BlockBandRow* p2 = j - 2 >= first_ ? factor_(j - 2) : nullptr;
    // Marquardt's damping of the block diagonal (RunPasses), 0 but for a step out of bounds.
    if (damping_ > 0) row.diag.diagonal() *= 1 + damping_;
    *f = row;
    // A Gauss-Newton row whose pivot is not SPD (rounding, far from the optimum) is damped
    // (Levenberg) until it is: damping changes the step, not the fixed point, and the
    // relinearisation passes go on until the deltas are small. An exact row is not: its
    // beyond-Gauss-Newton part is what made it indefinite, damped Newton steps from there
    // wandered off, and Refactor gives the instant Gauss-Newton rows instead. A track's first
    // instants are damped alike: with two observed instants (Solve's condition) the matrix is
    // positive definite, and a pivot that is not comes from rounding (steps of 2 ms beside gaps
    // of a second at a stiff weight); refused there, every solve of the stream had failed.
    const double scale = std::max(row.diag.trace() / 3, 1e-300);
    for (double mu = 1e-9; !FactorBlockRow(*f, p1, p2); mu *= 100) {
      if (mu > 1e3 || rows_ == OrientationRows::kExact) {
        failed_ = true;
        failed_at_ = j;
        return;
      }
      *f = row;
      f->diag.diagonal().array() += mu * scale;
    }
    Vec3& y = *y_(j);
    y = -grad;
    ForwardSubstituteBlockRow(*f, y.data(), p1 ? y_(j - 1)->data() : nullptr,
                              p2 ? y_(j - 2)->data() : nullptr);
  }
  OrientationRows rows() const override { return rows_; }
  bool failed() const { return failed_; }
  int64_t failed_at() const { return failed_at_; }

 private:
  int64_t sweep_begin_, from_, first_;
  OrientationRows rows_;
  double damping_;
  absl::FunctionRef<BlockBandRow*(int64_t)> factor_;
  absl::FunctionRef<Vec3*(int64_t)> y_;
  bool failed_ = false;
  int64_t failed_at_ = 0;
};

}  // namespace

RelinearizationRule RelinearizationRuleFor(double beta, double h) {
  RelinearizationRule rule;
  rule.settle_instants = kMaxSettleInstants;
  rule.radians = kMaxRelinearizeRadians;
  const double cutoff = CutoffFromWeight(beta, h);
  if (cutoff > 0 && h > 0) {
    rule.radians = std::min(kMaxRelinearizeRadians, kRelinearizePerCutoffStep * cutoff * h);
    const double instants = std::ceil(kSettlePeriods / cutoff / h);
    if (instants < static_cast<double>(kMaxSettleInstants)) {
      rule.settle_instants = std::max(kMinSettleInstants, static_cast<int64_t>(instants));
    }
  }
  rule.gauss_newton_radians = std::min(kGaussNewtonRelinearizeRadians, rule.radians);
  rule.seam_radians = kSeamFraction * rule.radians;
  return rule;
}

RelinearizationRule WithinOpenLoss(const RelinearizationRule& rule, int64_t missing) {
  if (missing <= 0) return rule;
  RelinearizationRule within = rule;
  const double growth = 1 + static_cast<double>(missing);
  within.radians /= std::sqrt(growth);
  within.seam_radians /= std::sqrt(growth);
  within.gauss_newton_radians /= growth;
  return within;
}

std::optional<Quat> OrientationRecursion::EstimateAt(int64_t j) const {
  if (j < first_ || j >= size()) return std::nullopt;
  return Estimate(j);
}

void OrientationRecursion::AddInstant(double time, const Quat* given) {
  Instant in;
  in.time = time;
  in.given_lin = given != nullptr;
  in.frame_begin = frame_first_ + static_cast<int64_t>(frame_time_.size());
  // The instant is linearised where the curve is heading (kept unless its first frame says
  // otherwise: AddFrame): the newest estimate turned on by the last relative rotation, scaled
  // to the step (eq. 18 with zero angular acceleration).
  Quat start = Quat::Identity();
  const int64_t n = size();
  if (given) {
    start = *given;
  } else if (n >= 2) {
    const Quat a = Estimate(n - 2), b = Estimate(n - 1);
    const double ratio = (time - At(n - 1).time) / (At(n - 1).time - At(n - 2).time);
    start = b * Exp(ratio * Log(a.conjugate() * b));
  } else if (n == 1) {
    start = Estimate(0);
  }
  instants_.push_back(in);
  lin_.resize(lin_.size() + 4);
  StoreQuat(start.normalized(), Lin(n));
  dirty_ = std::min(dirty_, std::max(first_, n - 2));
}

void OrientationRecursion::AddFrame(double weight, const std::array<double, 4>& q) {
  const int64_t n = size() - 1;
  const bool seen = weight > 0;
  frame_time_.push_back(At(n).time);
  frame_weight_.push_back(seen ? weight : 0.0);
  frame_q_.insert(frame_q_.end(), q.begin(), q.end());
  if (!seen) {
    std::fill_n(frame_q_.end() - 4, 4, 0.0);
    frame_q_[frame_q_.size() - 4] = 1;
    return;
  }
  if (!At(n).observed) {
    At(n).observed = true;
    ++observed_;
    observed_instants_.push_back(n);
    // The instant stays linearised at the prediction (AddInstant) once any solve has been made:
    // a smooth point, where the exact Hessian is positive definite. That holds for instants
    // arriving while no solve runs too (the lag after a gap, when nothing is due): the
    // prediction then extends the last solved estimates along the curve. The data is rough
    // (its angular accelerations are noise / h^2): linearised there, exact rows are indefinite
    // and relinearised over and over (15x the cost), a dozen such instants at once can make
    // the passes diverge, and a glitch's kink at a stiff weight gives Gauss-Newton steps that
    // crawl into the work bound. So the data is the start (as in batch, its sweeps
    // Gauss-Newton) only for a track's first instants and for a turn the prediction missed
    // over a gap: far from it after a step kPredictedStepRatio times the one before.
    Quat data = LoadQuat(q.data()).normalized();
    if (data.dot(LoadQuat(Lin(n))) < 0) data.coeffs() = -data.coeffs();
    const bool after_gap =
        n - 2 >= first_ &&
        At(n).time - At(n - 1).time > kPredictedStepRatio * (At(n - 1).time - At(n - 2).time);
    if (!At(n).given_lin &&
        (!solved_ ||
         (after_gap && AngleBetween(data, LoadQuat(Lin(n))) > kMaxPredictedStartRadians))) {
      StoreQuat(data, Lin(n));
      At(n).rough_lin = true;
    }
  }
  dirty_ = std::min(dirty_, std::max(first_, n - 2));
}

bool OrientationRecursion::Refactor(double damping) {
  const int64_t n = size();
  // Rows of the first two kept instants lack their predecessors unless the track starts there.
  const int64_t from = std::max(dirty_, first_ == 0 ? int64_t{0} : first_ + 2);
  if (from >= n) return true;
  const int64_t sweep_begin = std::max(first_, from - 2);
  const size_t frame_off = static_cast<size_t>(At(sweep_begin).frame_begin - frame_first_);
  const size_t frames = frame_time_.size() - frame_off;
  const Timeline tl(absl::MakeConstSpan(frame_time_).subspan(frame_off, frames));
  const OrientationProblem problem{&tl,
                                   absl::MakeConstSpan(frame_q_).subspan(4 * frame_off, 4 * frames),
                                   absl::MakeConstSpan(frame_weight_).subspan(frame_off, frames),
                                   beta_};
  const auto factor = [this](int64_t j) { return &At(j).factor; };
  const auto y = [this](int64_t j) { return &At(j).y; };
  const auto sweep = [&](OrientationRows rows) {
    for (int64_t j = from; j < n; ++j) At(j).rows = rows;
    RowFactorer sink(sweep_begin, from, first_, rows, damping, factor, y);
    SweepOrientation(
        problem, absl::MakeConstSpan(lin_).subspan(4 * static_cast<size_t>(sweep_begin - first_)),
        &sink);
    refactored_rows_ += n - from;
    return sink.failed() ? std::optional<int64_t>(sink.failed_at()) : std::nullopt;
  };
  // The exact Hessian unless an instant of the sweep is linearised at its data, or an exact
  // sweep over it met a pivot that is not SPD (next to a glitch the curve's kink can leave the
  // exact rows indefinite, and damped Newton steps then wandered off by radians): that instant
  // keeps Gauss-Newton's rows, which converge more slowly but to the same optimum.
  bool exact = true;
  for (int64_t j = sweep_begin; j < n && exact; ++j) {
    exact = !At(j).rough_lin && !At(j).gauss_newton;
  }
  std::optional<int64_t> failed_at =
      sweep(exact ? OrientationRows::kExact : OrientationRows::kGaussNewton);
  if (failed_at && exact) {
    At(*failed_at).gauss_newton = true;
    failed_at = sweep(OrientationRows::kGaussNewton);
  }
  if (failed_at) {
    dirty_ = std::min(from, *failed_at);
    return false;
  }
  dirty_ = n;
  return true;
}

void OrientationRecursion::BackSubstitute(int64_t low) {
  const int64_t n = size() - 1;
  for (int64_t j = n; j >= low; --j) {
    Instant& in = At(j);
    Vec3 d = in.factor.diag * in.y;
    if (j + 1 <= n) d.noalias() -= At(j + 1).factor.sub1.transpose() * At(j + 1).delta;
    if (j + 2 <= n) d.noalias() -= At(j + 2).factor.sub2.transpose() * At(j + 2).delta;
    in.delta = d;
  }
}

int64_t OrientationRecursion::FirstBeyondRule(int64_t low, const RelinearizationRule& rule) {
  for (int64_t j = low; j < size(); ++j) {
    const double threshold =
        At(j).rows == OrientationRows::kExact ? rule.radians : rule.gauss_newton_radians;
    if (At(j).delta.squaredNorm() > threshold * threshold) return j;
  }
  return -1;
}

double OrientationRecursion::LargestDelta(int64_t low) {
  double largest = 0;
  for (int64_t j = low; j < size(); ++j) largest = std::max(largest, At(j).delta.squaredNorm());
  return std::sqrt(largest);
}

void OrientationRecursion::RestartFromData(int64_t j) {
  const int64_t frames_end = frame_first_ + static_cast<int64_t>(frame_time_.size());
  for (int64_t k = std::max(first_, j - 2); k < size(); ++k) {
    const int64_t end = k + 1 < size() ? At(k + 1).frame_begin : frames_end;
    for (int64_t f = At(k).frame_begin; f < end; ++f) {
      const size_t i = static_cast<size_t>(f - frame_first_);
      if (frame_weight_[i] > 0) {
        StoreQuat(LoadQuat(&frame_q_[4 * i]).normalized(), Lin(k));
        At(k).rough_lin = true;
        break;
      }
    }
    At(k).delta.setZero();
  }
  dirty_ = std::min(dirty_, std::max(first_, j - 4));
}

bool OrientationRecursion::StartAtOptimum(const std::function<bool()>& cancelled) {
  if (observed_ < 2 || instants_.size() < 3) return false;
  const Timeline tl(frame_time_);
  const OrientationProblem problem{&tl, frame_q_, frame_weight_, beta_};
  std::vector<double> x = lin_;
  SolverControl control;
  control.cancelled = cancelled;
  const absl::StatusOr<SolverReport> report =
      SolveOrientationsExact(problem, {}, control, absl::MakeSpan(x));
  if (!report.ok() || !std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); })) {
    return false;  // the passes start from the data, as before a first solve
  }
  lin_ = std::move(x);
  for (Instant& in : instants_) {
    in.rough_lin = false;
    in.delta.setZero();
  }
  dirty_ = first_;
  return true;
}

void OrientationRecursion::Relinearize(int64_t j) {
  for (int64_t k = j; k < size(); ++k) {
    StoreQuat(Estimate(k).normalized(), Lin(k));
    At(k).delta.setZero();
    At(k).rough_lin = false;
  }
  dirty_ = std::min(dirty_, std::max(first_, j - 2));
}

std::optional<int64_t> OrientationRecursion::DampStep(int64_t low) {
  const int64_t damped_from = std::max(first_, low - 2);
  for (double damping = kStepDampingStart; damping <= kStepDampingMax;
       damping *= kStepDampingGrowth) {
    dirty_ = std::min(dirty_, damped_from);
    if (!Refactor(damping)) return std::nullopt;
    BackSubstitute(low);
    if (LargestDelta(low) <= kMaxStepRadians) return damped_from;
  }
  return std::nullopt;
}

int64_t OrientationRecursion::SettleFrom() const {
  const size_t settle = static_cast<size_t>(rule_.settle_instants);
  return observed_instants_.size() < settle
             ? first_
             : observed_instants_[observed_instants_.size() - settle];
}

int64_t OrientationRecursion::Anchored(int64_t from) const {
  const auto after = std::lower_bound(observed_instants_.begin(), observed_instants_.end(), from);
  return after - observed_instants_.begin() < kAnchorObserved ? first_ : *(after - kAnchorObserved);
}

bool OrientationRecursion::RunPasses(int64_t from) {
  const int64_t n = size() - 1;
  // Relinearising instant j refactors rows from j - 2, whose sweep starts at j - 4.
  const int64_t floor = first_ == 0 ? 0 : first_ + kKeptRows;
  const int64_t check_from = std::min(n, std::max(floor, SettleFrom()));
  const int64_t asked = Anchored(from);  // the oldest instant asked for, with its anchor
  const RelinearizationRule rule = WithinOpenLoss(
      rule_, observed_instants_.empty() ? 0 : n - observed_instants_.back());
  int64_t check_low = std::min(asked, check_from);
  double last_largest = std::numeric_limits<double>::infinity();
  const int64_t work_start = refactored_rows_;
  last_converged_ = false;
  for (int pass = 0; pass < kMaxPasses && refactored_rows_ - work_start < kMaxRefactoredRows;
       ++pass, ++last_passes_) {
    if (!Refactor(0)) return false;
    BackSubstitute(check_low);
    int64_t moved = FirstBeyondRule(check_low, rule);
    if (moved < 0) return last_converged_ = true;
    // The deltas before `moved` are within the rule, far inside the trust radius.
    std::optional<int64_t> damped_from;
    if (LargestDelta(moved) > kMaxStepRadians) {
      damped_from = DampStep(check_low);
      if (!damped_from) return false;
      moved = std::max(check_low, FirstBeyondRule(check_low, rule));  // the damped step is taken
    }
    // The run relinearised extends back to an instant that has hardly moved (seam_radians),
    // within what this pass checked.
    const int64_t seam_floor = std::max(check_low, floor);
    const double seam2 = rule.seam_radians * rule.seam_radians;
    while (moved > seam_floor && At(moved - 1).delta.squaredNorm() > seam2) {
      --moved;
    }
    Relinearize(moved);
    if (damped_from) {
      // Damped rows are not the system's: the next pass refactors them undamped, and checks
      // every instant again (a damped step is large, and moves older deltas as much).
      dirty_ = std::min(dirty_, *damped_from);
      continue;
    }
    // Instants older than the one moved were checked in this pass, and moving newer ones
    // changes their deltas only to second order: later passes check from it (or from the
    // oldest one asked for), which halves the back substitution at long settle depths. Not
    // so at very stiff weights, where a long stretch moves as one: a pass whose largest delta
    // did not shrink checks every instant again (kept narrow, the passes had relinearised the
    // same newest instants against a stale older stretch and diverged to hundreds of rad).
    const double largest = LargestDelta(moved);
    check_low = largest < last_largest ? std::min(asked, moved) : std::min(asked, check_from);
    last_largest = largest;
  }
  return true;
}

bool OrientationRecursion::Solve(int64_t from, absl::Span<double> out) {
  const int64_t n = size() - 1;
  if (!(observed_ >= 2 || (observed_ == 1 && size() == 1))) return false;
  last_passes_ = 0;
  bool ran = RunPasses(from);
  if (!(ran && last_converged_) && first_ == 0) {
    // The passes did not bring every delta within the rule: they have no objective to refuse a
    // step by, and from the data at a stiff weight (frames had come out 0.6 rad off) or on fast
    // spins at stiff weights (25 rad/s at 100 Hz: 12x the input's error) they did not
    // converge. While the recursion holds every frame so far, the result is the batch optimum
    // of those, solved from the data as the batch does (from the passes' point it was a local
    // minimum), and the next solve refactors from it.
    RestartFromData(first_);
    ran = StartAtOptimum() || RunPasses(from);
  }
  if (!ran) {
    // No optimum from here: the next solve starts again from the data (the batch's start).
    RestartFromData(dirty_);
    return false;
  }
  solved_ = true;
  // The passes back-substituted from the anchor before `from` (Anchored), so the second newest
  // instant is current too when a lag of 0 asks for the newest alone.
  newest_known_ = n >= 1 && n - 1 >= first_;
  if (newest_known_) {
    for (int k = 0; k < 2; ++k) {
      newest_time_[k] = At(n - 1 + k).time;
      newest_q_[k] = Estimate(n - 1 + k).normalized();
    }
  }
  const int64_t count = static_cast<int64_t>(out.size() / 4);
  for (int64_t j = from; j < from + count; ++j) {
    StoreQuat(Estimate(j).normalized(), &out[4 * (j - from)]);
  }
  return true;
}

bool OrientationRecursion::Predict(double time, Quat& out) const {
  if (!newest_known_ || !(newest_time_[1] > newest_time_[0])) return false;
  const double ratio = (time - newest_time_[1]) / (newest_time_[1] - newest_time_[0]);
  out = newest_q_[1] * Exp(ratio * Log(newest_q_[0].conjugate() * newest_q_[1]));
  return true;
}

void OrientationRecursion::Retain(int64_t from) {
  // Kept: the instants asked for, those still checked and the rows a refactor reads.
  const int64_t n = size();
  const int64_t keep = std::max<int64_t>(
      0, std::min({Anchored(from), SettleFrom(), std::min(dirty_, n)}) - kKeptRows);
  if (keep <= first_ || 2 * (keep - first_) < static_cast<int64_t>(instants_.size())) return;
  const size_t drop = static_cast<size_t>(keep - first_);
  const int64_t frame_keep = At(keep).frame_begin;
  const size_t frame_drop = static_cast<size_t>(frame_keep - frame_first_);
  instants_.erase(instants_.begin(), instants_.begin() + drop);
  lin_.erase(lin_.begin(), lin_.begin() + 4 * drop);
  frame_time_.erase(frame_time_.begin(), frame_time_.begin() + frame_drop);
  frame_weight_.erase(frame_weight_.begin(), frame_weight_.begin() + frame_drop);
  frame_q_.erase(frame_q_.begin(), frame_q_.begin() + 4 * frame_drop);
  first_ = keep;
  frame_first_ = frame_keep;
  while (!observed_instants_.empty() && observed_instants_.front() < first_) {
    observed_instants_.pop_front();
  }
}

}  // namespace posefair
