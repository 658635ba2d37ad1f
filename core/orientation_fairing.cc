// Levenberg-Marquardt on SO(3)^m: the step solves (H + lambda diag H) w = -grad with H the
// Gauss-Newton band from orientation_objective, then x_j <- x_j exp(w_j). Each iteration is two
// streaming passes: assemble + factor + forward-substitute, then back-substitute + update;
// cheap model steps come first and chord steps reuse the factor once it has done its job.
#include "core/orientation_fairing.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "core/banded.h"
#include "core/energy_band.h"
#include "core/large_buffer.h"
#include "core/quaternion.h"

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
// Model steps before the first factorisation (see SolveOrientationsExact).
constexpr int kModelSteps = 2;
// ... each of which must cut the gradient at least this much to be kept, and turn no instant
// by more than this (radians).
constexpr double kModelRatio = 0.1;
constexpr double kMaxModelTurn = 0.5;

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
                absl::Span<BlockBandRow> factor, absl::Span<double> y, Canceller& canceller)
      : fixed_(fixed),
        lambda_(lambda),
        refactor_(refactor),
        factor_(factor),
        y_(y),
        canceller_(canceller) {}

  bool wants_normal() const override { return refactor_; }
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
    BlockBandRow& f = factor_[j];
    if (refactor_) {
      if (lambda_ > 0) row.diag.diagonal() *= 1 + lambda_;
      f = row;
      if (!FactorBlockRow(f, j >= 1 ? &factor_[j - 1] : nullptr,
                          j >= 2 ? &factor_[j - 2] : nullptr)) {
        failed_ = true;
        return;
      }
    }
    double* y = &y_[3 * j];
    y[0] = -g[0];
    y[1] = -g[1];
    y[2] = -g[2];
    ForwardSubstituteBlockRow(f, y, j >= 1 ? y - 3 : nullptr, j >= 2 ? y - 6 : nullptr);
  }

  double gradient_norm() const { return std::sqrt(grad_squared_); }
  bool failed() const { return failed_; }

 private:
  absl::Span<const uint8_t> fixed_;
  double lambda_;
  bool refactor_;
  absl::Span<BlockBandRow> factor_;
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

}  // namespace

absl::StatusOr<SolverReport> SolveOrientationsExact(const OrientationProblem& problem,
                                                   absl::Span<const uint8_t> fixed,
                                                   const SolverControl& control,
                                                   absl::Span<double> x) {
  const int64_t m = problem.timeline->size();
  // Uninitialised on purpose (every entry is written before it is read): zero-filling these
  // costs as much as an iteration on long tracks.
  LargeBuffer<BlockBandRow> factor_storage(m);
  LargeBuffer<double> y_storage(3 * m);
  LargeBuffer<double> backup_storage(4 * m);
  const absl::Span<BlockBandRow> factor = factor_storage.span();
  const absl::Span<double> y = y_storage.span();
  const absl::Span<double> backup = backup_storage.span();

  struct Sweep {
    ObjectiveTerms terms;
    double gradient_norm;
    bool factored;
  };
  Canceller canceller(control.cancelled);
  const absl::Status cancelled = absl::CancelledError("smoothing cancelled");
  auto sweep = [&](double lambda, bool refactor = true) {
    FactoringSink sink(fixed, lambda, refactor, factor, y, canceller);
    const ObjectiveTerms t = SweepOrientation(problem, x, &sink);
    return Sweep{t, sink.gradient_norm(), !sink.failed()};
  };

  // Whether a candidate point may replace the current one. G is a sum of m terms, so its
  // rounding noise grows like sqrt(m) eps |G|; near the optimum of a long track the true
  // decrease is far below that (at m = 1e6 a step that cuts the gradient 1e4-fold changes G by
  // 1e-14 of 140). Within the noise, the gradient decides: it is computed term by term and
  // stays meaningful. Each residual r (a log of nearly equal unit quaternions) is itself
  // rounded by ~eps absolutely, so r^2 by ~2 eps |r|: on clean data (G ~ 1e-7) that, summed to
  // 2 eps sqrt(m G), is the larger noise, and without it a step that cut the gradient
  // 1e4-fold was refused for raising G by 3e-21, and the solve stalled at max_iterations.
  SolverReport report;
  auto better = [&](const ObjectiveTerms& t, double gradient_norm) {
    const double g = std::abs(report.end.objective), mm = static_cast<double>(m);
    const double noise = 16 * std::numeric_limits<double>::epsilon() *
                         (g * std::sqrt(mm) + 2 * std::sqrt(mm * g));
    return std::isfinite(t.objective) &&
           (t.objective <= report.end.objective ||
            (t.objective <= report.end.objective + noise &&
             gradient_norm < report.gradient_norm));
  };
  // x_j <- x_j exp(scale y_j), keeping the old value in case the step is rejected.
  auto move = [&](int64_t j, double scale) {
    double* q = &x[4 * j];
    std::copy_n(q, 4, &backup[4 * j]);
    const Vec3 step(scale * y[3 * j], scale * y[3 * j + 1], scale * y[3 * j + 2]);
    StoreQuat((LoadQuat(q) * Exp(step)).normalized(), q);
  };

  double lambda = 0;
  bool chord_ok = false;
  Sweep current;
  if (fixed.empty() && problem.beta > 0 && m >= 3) {
    // Cheap first steps: the exact gradient with the per-axis model H ~ 2 (W + beta D2^T D2) of
    // the normal matrix (right as u -> 0, and O(1) to factor on uniform steps). Each cuts the
    // gradient ~200-fold for the price of a gradient sweep; after them the iterate is close
    // enough that one real factorisation serves every later step as a chord (after a single
    // model step it is not, at strong smoothing: the chord rate there was 5e-2).
    GradientSink start(y, canceller);
    report.start = report.end = SweepOrientation(problem, x, &start);
    if (canceller.fired()) return cancelled;
    report.gradient_norm = report.initial_gradient_norm = start.gradient_norm();
    absl::StatusOr<PentadiagonalFactor> model =
        FactorEnergyBand(*problem.timeline, problem.weight, problem.beta);
    bool factored_here = false;
    for (int s = 0; s < kModelSteps && model.ok(); ++s) {
      const absl::StatusOr<bool> stop = ShouldStop(control, report);
      if (!stop.ok()) return stop.status();
      if (*stop) return report;
      model->Solve<3>(y.data(), 3);
      // The model is right for small relative rotations only. Where the data jumps (glitches,
      // tracker flips) it can ask an instant to turn by radians; such a step once lowered G
      // into a winding curve that Gauss-Newton could not leave (raw motion capture with 20
      // degree glitches: 9 degrees RMS instead of 0.4). Gauss-Newton proper takes over then.
      double largest_turn_squared = 0;
      for (int64_t j = 0; j < m; ++j) {
        const double t = Eigen::Map<const Vec3>(&y[3 * j]).squaredNorm();
        largest_turn_squared = std::max(largest_turn_squared, 0.25 * t);
      }
      if (largest_turn_squared > kMaxModelTurn * kMaxModelTurn) break;
      ++report.iterations;
      for (int64_t j = 0; j < m; ++j) move(j, 0.5);  // H = 2 (W + beta D2^T D2)
      const bool last = s + 1 == kModelSteps;
      Sweep candidate;
      if (last) {
        candidate = sweep(lambda);
      } else {
        GradientSink next(y, canceller);
        candidate = Sweep{SweepOrientation(problem, x, &next), next.gradient_norm(), false};
      }
      if (canceller.fired()) return cancelled;
      // A model step must also earn its keep: where the per-axis model is poor (very strong
      // smoothing of fast rotations) it can lower G a little yet lead Gauss-Newton astray.
      if (!better(candidate.terms, candidate.gradient_norm) ||
          candidate.gradient_norm > kModelRatio * report.gradient_norm) {
        std::copy(backup.begin(), backup.end(), x.begin());
        break;
      }
      report.end = candidate.terms;
      report.gradient_norm = candidate.gradient_norm;
      if (last) {
        current = candidate;
        factored_here = true;
        chord_ok = true;
      }
    }
    if (!factored_here) current = sweep(lambda);
  } else {
    current = sweep(lambda);
    report.start = report.end = current.terms;
    report.gradient_norm = report.initial_gradient_norm = current.gradient_norm;
  }
  while (true) {
    const absl::StatusOr<bool> stop = ShouldStop(control, report);
    if (!stop.ok()) return stop.status();
    if (*stop) break;
    ++report.iterations;
    bool accepted = false;
    if (current.factored) {
      BackSubstituteBlock(factor, y, [&](int64_t j) { move(j, 1.0); });
      const double next_lambda = lambda > kInitialDamping ? lambda / kDampingGrowth : 0;
      // Keep the factor while the last step cut the gradient well: a chord step then costs a
      // gradient sweep, not an assembly and a factorisation.
      const bool refactor = !(chord_ok && lambda == 0 && next_lambda == 0);
      const Sweep candidate = sweep(next_lambda, refactor);
      if (canceller.fired()) return cancelled;
      if (better(candidate.terms, candidate.gradient_norm)) {
        accepted = true;
        // Measured, not assumed: a step that fell short of the ratio (chord or not) sends the
        // next one back to a fresh factor.
        chord_ok = candidate.gradient_norm <= kChordRatio * report.gradient_norm;
        lambda = next_lambda;
        current = candidate;
        report.end = candidate.terms;
        report.gradient_norm = candidate.gradient_norm;
      } else {
        std::copy(backup.begin(), backup.end(), x.begin());
        chord_ok = false;
      }
    }
    if (!accepted) {
      lambda = lambda == 0 ? kInitialDamping : lambda * kDampingGrowth;
      // Past this no damped step lowers G at working precision: stop, converged stays false.
      if (lambda > kMaxDamping) break;
      current = sweep(lambda);
    }
    if (canceller.fired()) return cancelled;
  }
  return report;
}

}  // namespace posefair
