// Levenberg-Marquardt on SO(3)^m: the step solves (H + lambda diag H) w = -grad with H the
// Gauss-Newton band from orientation_objective, then x_j <- x_j exp(w_j). Each iteration is two
// streaming passes: assemble + factor + forward-substitute, then back-substitute + update;
// a chordal start comes first and chord steps reuse the factor once it has done its job.
#include "core/batch/internal/orientation_fairing.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "absl/strings/str_format.h"
#include "core/batch/internal/chordal_start.h"
#include "core/numerics/internal/banded.h"
#include "core/numerics/internal/large_buffer.h"
#include "core/numerics/quaternion.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

// Damping schedule: pure Gauss-Newton steps while they are accepted (they converge in a handful
// of iterations here), Marquardt damping of the diagonal when one is not.
constexpr double kInitialDamping = 1e-4;
constexpr double kDampingGrowth = 10;
constexpr double kMaxDamping = 1e12;
// A step that cut the gradient by this much or more earns the next one a kept factor: the
// iterates then move so little that the old normal matrix is as good as a new one.
constexpr double kChordRatio = 1e-3;
// A solve the gradient rule ends (see StepStillLarge) is over only once the step the factor in
// hand gives is at most kConvergedStepPerTolerance x tolerance radians, and never less than
// kMinConvergedStepRadians. At the default tolerance: 1e-7 rad.
constexpr double kConvergedStepPerTolerance = 1000;
constexpr double kMinConvergedStepRadians = 1e-8;
// Polls SolverControl::cancelled for the sinks below, remembering once it fired.
class Canceller {
 public:
  explicit Canceller(const std::function<bool()>& cancelled) : cancelled_(cancelled) {}
  bool Poll() {
    if (!fired_ && cancelled_ && cancelled_()) fired_ = true;
    return fired_;
  }
  bool fired() const { return fired_; }

 private:
  const std::function<bool()>& cancelled_;
  bool fired_ = false;
};

// Takes the rows as the objective's sweep produces them and factors them on the spot, so the
// normal matrix is never stored unfactored nor read back (memory traffic dominates otherwise).
// With refactor = false it keeps the factor it finds (a chord step: the normal matrix of an
// earlier iterate, which is fine because only the gradient must be exact) and skips assembly.
class FactoringSink : public OrientationRowSink {
 public:
  FactoringSink(absl::Span<const uint8_t> fixed, double lambda, bool refactor,
                OrientationRows rows, absl::Span<PackedBlockRow> factor, absl::Span<double> y,
                Canceller& canceller)
      : fixed_(fixed),
        lambda_(lambda),
        refactor_(refactor),
        rows_(rows),
        factor_(factor),
        y_(y),
        canceller_(canceller) {}

  bool wants_normal() const override { return refactor_; }
  OrientationRows rows() const override { return rows_; }
  bool Abandon() override { return canceller_.Poll(); }

  void Row(int64_t j, const Vec3& grad, BlockBandRow& row) override {
    Vec3 g = grad;
    if (!fixed_.empty()) {
      // Fixed instants: zero gradient and an identity row without coupling: zero step.
      if (fixed_[j]) {
        g.setZero();
        row.diag.setIdentity();
        row.sub1.setZero();
        row.sub2.setZero();
      }
      if (j >= 1 && fixed_[j - 1]) row.sub1.setZero();
      if (j >= 2 && fixed_[j - 2]) row.sub2.setZero();
    }
    grad_squared_ += g.squaredNorm();
    if (failed_) return;
    double* y = &y_[3 * j];
    y[0] = -g[0];
    y[1] = -g[1];
    y[2] = -g[2];
    if (refactor_) {
      // The two rows before j, unpacked, are what factoring row j reads.
      if (lambda_ > 0) row.diag.diagonal() *= 1 + lambda_;
      BlockBandRow& f = last_[j % 2];  // row j-2's slot
      BlockBandRow& prev1 = last_[(j + 1) % 2];
      const BlockBandRow prev2 = f;
      f = row;
      if (!FactorBlockRow(f, j >= 1 ? &prev1 : nullptr, j >= 2 ? &prev2 : nullptr)) {
        failed_ = true;
        return;
      }
      factor_[j] = PackedBlockRow::Pack(f);
      ForwardSubstituteBlockRow(f, y, j >= 1 ? y - 3 : nullptr, j >= 2 ? y - 6 : nullptr);
    } else {
      ForwardSubstituteBlockRow(factor_[j], y, j >= 1 ? y - 3 : nullptr, j >= 2 ? y - 6 : nullptr);
    }
  }

  double gradient_norm() const { return std::sqrt(grad_squared_); }
  bool failed() const { return failed_; }

 private:
  absl::Span<const uint8_t> fixed_;
  double lambda_;
  bool refactor_;
  OrientationRows rows_;
  absl::Span<PackedBlockRow> factor_;
  BlockBandRow last_[2];  // factored rows j-1 and j-2, by j % 2
  absl::Span<double> y_;
  Canceller& canceller_;
  double grad_squared_ = 0;
  bool failed_ = false;
};

// Collects -grad into y and |grad|, without assembling the normal matrix.
class GradientSink : public OrientationRowSink {
 public:
  GradientSink(absl::Span<double> y, Canceller& canceller) : y_(y), canceller_(canceller) {}
  bool wants_normal() const override { return false; }
  bool Abandon() override { return canceller_.Poll(); }
  void Row(int64_t j, const Vec3& grad, BlockBandRow&) override {
    for (int d = 0; d < 3; ++d) y_[3 * j + d] = -grad[d];
    grad_squared_ += grad.squaredNorm();
  }
  double gradient_norm() const { return std::sqrt(grad_squared_); }

 private:
  absl::Span<double> y_;
  Canceller& canceller_;
  double grad_squared_ = 0;
};

// One Levenberg-Marquardt solve as named steps (the shape of Ceres' trust-region minimizer):
// IterationZero, then ChordalStep, then per iteration ComputeStep, IsStepSuccessful, and
// AcceptStep or RejectStep with IncreaseDamping. Class invariant: between steps, x is the
// current point, report_.end and report_.gradient_norm are its G and |grad|, and current_
// holds the factor and -grad of the next step at damping lambda_.
class OrientationMinimizer {
 public:
  OrientationMinimizer(const OrientationProblem& problem, absl::Span<const uint8_t> fixed,
                       const SolverControl& control, absl::Span<double> x)
      : problem_(problem),
        fixed_(fixed),
        control_(WithRoundingFloor(control, problem.timeline->size(),
                                    problem.timeline->MedianStep(), problem.beta)),
        x_(x),
        m_(problem.timeline->size()),
        // Uninitialised on purpose (every entry is written before it is read): zero-filling
        // these costs as much as an iteration on long tracks.
        y_storage_(3 * m_),
        backup_storage_(4 * m_),
        y_(y_storage_.span()),
        backup_(backup_storage_.span()),
        canceller_(control.cancelled) {}

  absl::StatusOr<SolverReport> Run() {
    if (UsesChordalStart()) {
      RETURN_IF_ERROR(ChordalStep());
      if (stopped_early_) return report_;
    } else {
      current_ = Sweep(lambda_);
      report_.start = report_.end = current_.terms;
      report_.gradient_norm = report_.initial_gradient_norm = current_.gradient_norm;
    }
    while (true) {
      const absl::StatusOr<bool> stop = ShouldStop(control_, report_);
      if (!stop.ok()) return stop.status();
      if (*stop && !StepStillLarge()) break;
      ++report_.iterations;
      bool accepted = false;
      if (current_.factored) {
        ComputeStep();
        const double next_lambda = lambda_ > kInitialDamping ? lambda_ / kDampingGrowth : 0;
        // Keep the factor while the last step cut the gradient well: a chord step then costs a
        // gradient sweep, not an assembly and a factorisation.
        const bool refactor = !(chord_ok_ && lambda_ == 0 && next_lambda == 0);
        const SweepResult candidate = Sweep(next_lambda, refactor);
        if (canceller_.fired()) return CancelledAfter(report_);
        accepted = IsStepSuccessful(candidate);
        if (accepted) {
          AcceptStep(candidate, next_lambda);
        } else {
          RejectStep();
        }
      }
      if (!accepted && !IncreaseDamping()) break;
      if (canceller_.fired()) return CancelledAfter(report_);
    }
    return report_;
  }

 private:
  struct SweepResult {
    ObjectiveTerms terms;
    double gradient_norm = 0;
    bool factored = false;
  };

  absl::Span<PackedBlockRow> Factor() {
    if (!factor_storage_) factor_storage_.emplace(m_);
    return factor_storage_->span();
  }

  // Assembles, factors and forward-substitutes at damping lambda (or only the latter with the
  // kept factor when refactor is false). Rows that are not positive definite are assembled
  // again as 2 J^T J (OrientationRows): at a very stiff weight a point far from the optimum
  // makes the cross term's rows indefinite, and Marquardt's damping of diagonals that large
  // left steps too short to get anywhere in max_iterations.
  SweepResult Sweep(double lambda, bool refactor = true) {
    SweepResult result = SweepRows(lambda, refactor, OrientationRows::kGaussNewton);
    if (refactor && !result.factored && !canceller_.fired()) {
      result = SweepRows(lambda, refactor, OrientationRows::kJacobianProduct);
    }
    return result;
  }

  // One sweep with the given rows. The first sweep writes a fresh factor: with run_jobs, its
  // pages are faulted in by a second job ahead of the sweep (which stays on this thread).
  SweepResult SweepRows(double lambda, bool refactor, OrientationRows rows) {
    const bool fresh = !factor_storage_.has_value();
    FactoringSink sink(fixed_, lambda, refactor, rows, Factor(), y_, canceller_);
    ObjectiveTerms t;
    auto sweep = [&] { t = SweepOrientation(problem_, x_, &sink); };
    if (fresh && control_.run_jobs && m_ >= kPrefaultInstants) {
      control_.run_jobs({sweep, [this] { PrefaultScratch(); }});
    } else {
      sweep();
    }
    return SweepResult{t, sink.gradient_norm(), !sink.failed()};
  }

  // The fresh factor's pages, and y_'s and backup_'s, faulted in a block of instants at a time
  // in the order the first sweep (and the step after it) write them.
  void PrefaultScratch() {
    constexpr int64_t kBlock = int64_t{1} << 13;
    for (int64_t j = 0; j < m_; j += kBlock) {
      const size_t a = static_cast<size_t>(j), b = static_cast<size_t>(std::min(m_, j + kBlock));
      factor_storage_->Prefault(a, b);
      y_storage_.Prefault(3 * a, 3 * b);
      backup_storage_.Prefault(4 * a, 4 * b);
    }
  }

  // -grad into y_ and the terms, without the normal matrix.
  SweepResult GradientSweep() {
    GradientSink sink(y_, canceller_);
    const ObjectiveTerms t = SweepOrientation(problem_, x_, &sink);
    return SweepResult{t, sink.gradient_norm(), false};
  }

  // Whether a candidate point may replace the current one. G is a sum of m terms, so its
  // rounding noise grows like sqrt(m) eps |G|; near the optimum of a long track the true
  // decrease is far below that. Within the noise, the gradient decides: it is computed term by
  // term and stays meaningful. Each residual r (a log of nearly equal unit quaternions) is
  // itself rounded by ~eps absolutely, so r^2 by ~2 eps |r|, summed to 2 eps sqrt(m G): on
  // clean data (G ~ 1e-7) the larger noise.
  bool IsStepSuccessful(const SweepResult& t) const {
    const double g = std::abs(report_.end.objective), mm = static_cast<double>(m_);
    const double noise =
        16 * std::numeric_limits<double>::epsilon() * (g * std::sqrt(mm) + 2 * std::sqrt(mm * g));
    return std::isfinite(t.terms.objective) &&
           (t.terms.objective <= report_.end.objective ||
            (t.terms.objective <= report_.end.objective + noise &&
             t.gradient_norm < report_.gradient_norm));
  }

  // x_j <- x_j exp(scale y_j), keeping the old value in case the step is rejected.
  void Move(int64_t j, double scale) {
    double* q = &x_[4 * j];
    std::copy_n(q, 4, &backup_[4 * j]);
    const Vec3 step(scale * y_[3 * j], scale * y_[3 * j + 1], scale * y_[3 * j + 2]);
    StoreQuat((LoadQuat(q) * Exp(step)).normalized(), q);
  }

  // The Gauss-Newton (or damped) step from the factor in hand, applied to x (the one
  // PeekStep left in y_, if any).
  void ComputeStep() {
    if (step_in_y_) {
      for (int64_t j = 0; j < m_; ++j) Move(j, 1.0);
      step_in_y_ = false;
      return;
    }
    BackSubstituteBlock(absl::Span<const PackedBlockRow>(Factor()), y_,
                        [&](int64_t j) { Move(j, 1.0); });
  }

  // The step from the factor in hand into y_, x unchanged; its largest rotation, radians.
  double PeekStep() {
    double most = 0;
    BackSubstituteBlock(absl::Span<const PackedBlockRow>(Factor()), y_, [&](int64_t j) {
      const double* w = &y_[3 * j];
      most = std::max(most, w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    });
    step_in_y_ = true;
    return std::sqrt(most);
  }

  // Whether a solve the gradient rule has just ended goes on. The rule reads |grad| against
  // the start's, and at strong weights the start's is the data's roughness times beta: the
  // rule held with a smooth error of ~1e-5 rad left (2 Hz at 1 kHz, 2.4 rad/s turns), which two
  // more steps remove. So the step the factor in hand gives decides, unless the rounding
  // floor, the target objective or the iteration limit ended the solve.
  bool StepStillLarge() {
    if (!report_.converged || !current_.factored || report_.iterations == 0 ||
        report_.gradient_norm <= control_.gradient_floor ||
        report_.end.objective <= control_.target_objective ||
        report_.iterations >= control_.max_iterations) {
      return false;
    }
    const double step = PeekStep();
    const double bound =
        std::max(kMinConvergedStepRadians, kConvergedStepPerTolerance * control_.tolerance);
    if (step > bound) return true;
    report_.message += absl::StrFormat(" (next step %.2g rad)", step);
    return false;
  }

  void AcceptStep(const SweepResult& candidate, double next_lambda) {
    // Measured, not assumed: a step that fell short of the ratio (chord or not) sends the next
    // one back to a fresh factor.
    chord_ok_ = candidate.gradient_norm <= kChordRatio * report_.gradient_norm;
    lambda_ = next_lambda;
    current_ = candidate;
    report_.end = candidate.terms;
    report_.gradient_norm = candidate.gradient_norm;
  }

  void RejectStep() {
    std::copy(backup_.begin(), backup_.end(), x_.begin());
    chord_ok_ = false;
  }

  // Raises the damping and refactors; false (kNoProgress) once it passes kMaxDamping, where no
  // damped step lowers G at working precision.
  bool IncreaseDamping() {
    lambda_ = lambda_ == 0 ? kInitialDamping : lambda_ * kDampingGrowth;
    if (lambda_ > kMaxDamping) {
      Terminate(report_, TerminationType::kNoProgress,
                absl::StrFormat("no damped step lowers G at working precision (damping %.3g) "
                                "after %d iterations, relative gradient %.3g",
                                lambda_, report_.iterations,
                                report_.gradient_norm / report_.initial_gradient_norm));
      return false;
    }
    current_ = Sweep(lambda_);
    return true;
  }

  // The chordal start serves an unconstrained smoothing solve.
  bool UsesChordalStart() const { return fixed_.empty() && problem_.beta > 0 && m_ >= 3; }

  // Evaluates the start, then moves to the chordal start (chordal_start.h) when it lowers G
  // (IsStepSuccessful): one scalar factorisation with four right-hand sides that cuts the
  // gradient 1e5-1e9-fold on tracked data at every strength, after which one block
  // factorisation serves the remaining steps as chords. Leaves current_ factored at lambda_.
  absl::Status ChordalStep() {
    const SweepResult start = GradientSweep();
    report_.start = report_.end = start.terms;
    if (canceller_.fired()) return CancelledAfter(report_);
    report_.gradient_norm = report_.initial_gradient_norm = start.gradient_norm;
    const absl::StatusOr<bool> stop = ShouldStop(control_, report_);
    if (!stop.ok()) return stop.status();
    if (*stop) {
      stopped_early_ = true;
      return absl::OkStatus();
    }
    std::copy(x_.begin(), x_.end(), backup_.begin());
    if (ChordalStart(problem_, backup_, x_).ok()) {
      const SweepResult candidate = Sweep(lambda_);
      if (canceller_.fired()) return CancelledAfter(report_);
      if (IsStepSuccessful(candidate)) {
        ++report_.iterations;
        report_.end = candidate.terms;
        report_.gradient_norm = candidate.gradient_norm;
        current_ = candidate;
        chord_ok_ = true;
        return absl::OkStatus();
      }
    }
    std::copy(backup_.begin(), backup_.end(), x_.begin());
    current_ = Sweep(lambda_);
    return absl::OkStatus();
  }

  const OrientationProblem& problem_;
  const absl::Span<const uint8_t> fixed_;
  const SolverControl control_;
  const absl::Span<double> x_;
  const int64_t m_;
  // The block factor (192 bytes an instant), made at the first factoring sweep: the chordal
  // start's scalar factor is gone by then, so the two never add up in the peak.
  std::optional<LargeBuffer<PackedBlockRow>> factor_storage_;
  LargeBuffer<double> y_storage_;
  LargeBuffer<double> backup_storage_;
  const absl::Span<double> y_;
  const absl::Span<double> backup_;
  Canceller canceller_;
  SolverReport report_;
  SweepResult current_;
  double lambda_ = 0;
  bool chord_ok_ = false;
  bool stopped_early_ = false;  // the stopping rule held at the start
  bool step_in_y_ = false;      // y_ holds the next step (PeekStep), not L^-1 (-grad)
};

}  // namespace

absl::StatusOr<SolverReport> SolveOrientationsExact(const OrientationProblem& problem,
                                                    absl::Span<const uint8_t> fixed,
                                                    const SolverControl& control,
                                                    absl::Span<double> x) {
  OrientationMinimizer minimizer(problem, fixed, control, x);
  return minimizer.Run();
}

}  // namespace posefair
