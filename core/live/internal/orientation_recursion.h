// Eq. (23) over the frames of a live track received so far, in error-state form: the batch
// Gauss-Newton optimum of every frame so far at any recent instant, in O(depth) a solve.
#ifndef POSEFAIR_CORE_LIVE_INTERNAL_ORIENTATION_RECURSION_H_
#define POSEFAIR_CORE_LIVE_INTERNAL_ORIENTATION_RECURSION_H_

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <vector>

#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/numerics/internal/banded.h"
#include "core/numerics/quaternion.h"

namespace posefair {

// Each instant j has a linearisation point lin_j; the estimate is lin_j exp(delta_j), and delta
// solves the Gauss-Newton system H delta = -g of eq. (23) linearised at every lin
// (orientation_objective.h), block pentadiagonal. As in position_recursion.h its LDL^T is kept
// row by row in time order, each row final once the instants two after it have arrived, and the
// back substitution from the newest instant gives delta at every instant asked for.
//
// The system is exact only at its linearisation point: a delta of size d leaves an error of
// order d^2. So when an instant's delta exceeds the threshold after a solve, it is moved to its
// estimate (lin_j <- lin_j exp(delta_j), delta_j <- 0) with every newer instant, and the rows
// from two before it are refactored ("fluid" relinearisation, as iSAM2 does on a tree). New
// instants move most, so this is mostly the last rows; instants settle as they age, and those
// older than the settle depth are no longer checked unless asked for.
// A pass whose step turns an instant beyond the trust radius (kMaxStepRadians) is damped first
// (Levenberg-Marquardt on the rows from the oldest instant checked), as the batch solver damps
// the steps it refuses.

// How a recursion at weight beta and step h relinearises (RelinearizationRuleFor).
struct RelinearizationRule {
  // The delta beyond which an instant whose row is the exact Hessian (its sweep met no instant
  // linearised at its data) is relinearised. The error d^2 leaves at one instant adds up over
  // the ~1 / (cutoff h) instants the smoother averages, with weights that grow with beta: at a
  // fixed threshold the error grows as the cutoff per step falls (orientation_recursion.cc has
  // the measurements). So it is kRelinearizePerCutoffStep x cutoff x h, at most
  // kMaxRelinearizeRadians (soft weights would otherwise get millirad thresholds).
  double radians = 0;
  // The same for an instant whose row is Gauss-Newton's (its sweep covered an instant linearised
  // at its data, where the exact Hessian can be indefinite): the error is then ~0.04 d.
  double gauss_newton_radians = 0;
  // Relinearising from instant j leaves the instants before it at their old lin: a step of
  // |delta_{j-1}| between neighbours, which the energy term weighs as an angular acceleration
  // of that size / h^2. So the run relinearised starts at an instant whose delta is at most
  // kSeamFraction x radians (earlier than the first instant beyond `radians`).
  double seam_radians = 0;
  // How far back from the newest instant deltas are checked, in observed instants:
  // kSettlePeriods periods of the cutoff, from kMinSettleInstants to kMaxSettleInstants.
  // Instants older than it keep the delta they have, so the cap bounds the stiffest weight
  // solved exactly: at 2048 a 0.5 Hz cutoff at 1 kHz (3000 instants) was 1.2e-6 rad off and
  // 0.39 Hz up to 3 rad with glitches; at 8192 (0.18 Hz at 1 kHz) 3.4e-8 and 4e-6, for 7% more
  // time at 0.5 Hz.
  int64_t settle_instants = 0;
};

inline constexpr double kRelinearizePerCutoffStep = 0.08;
inline constexpr double kMaxRelinearizeRadians = 2e-4;
inline constexpr double kGaussNewtonRelinearizeRadians = 1e-5;
inline constexpr double kSeamFraction = 0.25;
inline constexpr double kSettlePeriods = 1.5;
inline constexpr int64_t kMinSettleInstants = 8;
inline constexpr int64_t kMaxSettleInstants = 8192;
inline constexpr int64_t kAnchorObserved = 2;

// The rule for weight beta > 0 at a typical step h > 0 (the median step).
RelinearizationRule RelinearizationRuleFor(double beta, double h);

// `rule` while the newest `missing` instants are missing (a tracking loss still open): frames
// asked for there extrapolate the observed end, which multiplies its error by about
// 1 + missing. An exact row's error goes as delta^2, so its threshold (and the seam) is divided
// by sqrt(1 + missing); a Gauss-Newton row's goes as delta, so its threshold by 1 + missing.
RelinearizationRule WithinOpenLoss(const RelinearizationRule& rule, int64_t missing);

// A new instant after a gap (a step more than kPredictedStepRatio times the one before it) is
// linearised at its data instead of the prediction when the two are farther apart than
// kMaxPredictedStartRadians: a turn the prediction missed over the gap. Within the track's
// rhythm the prediction is kept however far the data is (a glitch then starts at a smooth
// point, not at its kink: OrientationRecursion::AddFrame).
inline constexpr double kMaxPredictedStartRadians = 0.1;
inline constexpr double kPredictedStepRatio = 3;

// The trust radius of a relinearisation pass (radians): a Gauss-Newton step that turns a checked
// instant further is damped (Marquardt: the rows' block diagonals times 1 + lambda, the schedule
// in orientation_recursion.cc) until it does not. Steps are of the noise's size once a
// stream runs, and a glitch started at its data is ~its own size off; the undamped steps from a
// glitch among instants linearised at their data after a gap reached tens of radians, and the
// passes then diverged. At 0.5 rad the damping also slowed a glitch's legitimate first steps
// (0.7 rad) into the work bound at stiff weights; from 1 rad up the fr2_desk cases were all
// within 6.5e-7 rad of the batch optimum (fixed_lag_smoother_test's
// GlitchesAfterGapsAtStiffWeightsAreStillTheBatchOptimum).
inline constexpr double kMaxStepRadians = 1.5;

// Class invariant: instants_[j - first_] holds instant j for first_ <= j < size(); rows before
// dirty_ are factored at their final matrix rows and the lin they hold; the frame columns hold
// the frames of every kept instant, oldest first.
class OrientationRecursion {
 public:
  // beta > 0; rule.settle_instants >= 1.
  OrientationRecursion(double beta, const RelinearizationRule& rule) : beta_(beta), rule_(rule) {}

  // Instant size() at `time`, strictly after the previous one, linearised at `start` (another
  // recursion's estimate there) when given, else where the curve is heading (AddFrame).
  void AddInstant(double time, const Quat* start = nullptr);
  // A measurement of the newest instant (w, x, y, z, any non-zero norm); weight 0 is a missing
  // frame (its values are not read).
  void AddFrame(double weight, const std::array<double, 4>& q);

  int64_t size() const { return first_ + static_cast<int64_t>(instants_.size()); }
  int64_t first() const { return first_; }
  // The current estimate of instant j (the last back substitution's), if it is kept.
  std::optional<Quat> EstimateAt(int64_t j) const;

  // The optimum at instants from, from + 1, ..., as many as `out` holds (unit quaternions, 4
  // doubles each, at most size() - from). False when there is none yet (fewer than two observed
  // instants, one if it is the only instant), or when no damping makes a pivot positive
  // definite or brings a step within kMaxStepRadians. Where the passes end (their work bound)
  // with a delta beyond the rule while every frame is kept (first() == 0), the values are the
  // batch optimum of the frames so far instead (StartAtOptimum, from the data).
  bool Solve(int64_t from, absl::Span<double> out);

  // Instants before `from` are no longer solved for and may be dropped.
  void Retain(int64_t from);

  // Linearises every kept instant at the batch optimum of the kept frames (the exact solver,
  // orientation_fairing.h) and marks all rows for refactoring: a recursion fed a long history
  // at once (a rebuild at a new beta) then solves in one pass. Relinearising the history from
  // its data over many solves left old instants rough for good; from the chordal start, at a
  // stiff weight on a long turn (0.05 Hz at 100 Hz after 17 s of 1 rad/s), the undamped passes
  // have no objective to refuse a step by and diverged (deltas of 1e23 rad, frames out 1 rad
  // off). Solve does the same when its passes do not converge while every frame is kept.
  // False, doing nothing, with fewer than two observed instants or where the solve fails (or
  // `cancelled`, polled once an iteration, fires).
  bool StartAtOptimum(const std::function<bool()>& cancelled = {});

  // Where the curve heads at `time`: the last solve's two newest estimates extrapolated along
  // their geodesic. False before a solve that reached two instants.
  bool Predict(double time, Quat& out) const;

  // Refactored rows so far (the work the relinearisation costs), and the relinearisation passes
  // of the latest solve.
  int64_t refactored_rows() const { return refactored_rows_; }
  int last_passes() const { return last_passes_; }

 private:
  struct Instant {
    double time = 0;
    int64_t frame_begin = 0;  // global frame index of its first frame
    bool observed = false;
    // lin is the instant's data (rough), not an estimate or a prediction from solved ones; and
    // the rows its row was factored as (kExact for sweeps over no rough lin, or kGaussNewton),
    // which sets its relinearisation threshold.
    bool rough_lin = false;
    bool given_lin = false;  // lin came from AddInstant's `start`: kept whatever the data
    OrientationRows rows = OrientationRows::kGaussNewton;
    // An exact sweep over this instant failed to factor: sweeps over it use Gauss-Newton's rows.
    bool gauss_newton = false;
    BlockBandRow factor = BlockBandRow::Zero();  // D_j^-1, L(j,j-1), L(j,j-2)
    Vec3 y = Vec3::Zero();                        // L^-1 (-g)
    Vec3 delta = Vec3::Zero();                    // from the latest back substitution
  };
  Instant& At(int64_t j) { return instants_[static_cast<size_t>(j - first_)]; }
  const Instant& At(int64_t j) const { return instants_[static_cast<size_t>(j - first_)]; }
  double* Lin(int64_t j) { return &lin_[4 * static_cast<size_t>(j - first_)]; }
  Quat Estimate(int64_t j) const {
    return LoadQuat(&lin_[4 * static_cast<size_t>(j - first_)]) * Exp(At(j).delta);
  }

  // Refactors, back-substitutes and relinearises until no delta checked (the settle depth and
  // every instant from `from` on) is beyond the rule, or the work bound of one solve is reached
  // (the next solve goes on from there). False if a pivot is not SPD or no damping brings a
  // step within kMaxStepRadians.
  bool RunPasses(int64_t from);
  // Refactors the rows from low - 2 with rising damping until the step is within
  // kMaxStepRadians; the first damped row, or none if no damping does.
  std::optional<int64_t> DampStep(int64_t low);
  // Linearises rows dirty_..size()-1 at lin and factors them, their block diagonals times
  // 1 + damping; false if a pivot is not SPD.
  bool Refactor(double damping);
  // The oldest instant still checked: the settle depth counts observed instants, since the
  // missing ones of a tracking loss do not settle (their values follow both ends of the loss).
  int64_t SettleFrom() const;
  // The instant kAnchorObserved observed instants before `from` (or the oldest kept): instants
  // asked for inside a tracking loss are checked and kept together with the observed end
  // before the loss, whose rows a relinearisation of theirs refactors.
  int64_t Anchored(int64_t from) const;
  // delta for instants low..size()-1.
  void BackSubstitute(int64_t low);
  // The oldest instant from low on whose delta is beyond `rule`'s threshold, or -1.
  int64_t FirstBeyondRule(int64_t low, const RelinearizationRule& rule);
  // max |delta| over instants low..size()-1.
  double LargestDelta(int64_t low);
  // lin <- estimate and delta <- 0 for instants j..size()-1.
  void Relinearize(int64_t j);
  // lin <- the instant's first observed frame (as the batch starts) from j - 2 on.
  void RestartFromData(int64_t j);

  double beta_;
  RelinearizationRule rule_;
  // The last solve's two newest instants: times and estimates, older first.
  bool newest_known_ = false;
  double newest_time_[2] = {0, 0};
  Quat newest_q_[2];
  int64_t first_ = 0;
  int64_t dirty_ = 0;
  int64_t observed_ = 0;
  std::deque<int64_t> observed_instants_;  // the kept observed instants, oldest first
  int64_t frame_first_ = 0;  // global index of frames_[0]
  std::vector<Instant> instants_;
  std::vector<double> lin_;  // 4 per kept instant, the layout the objective sweeps
  // The kept frames, by column (the layout the objective sweeps): their instant's time, weight
  // and value.
  std::vector<double> frame_time_, frame_weight_, frame_q_;
  int64_t refactored_rows_ = 0;
  int last_passes_ = 0;
  bool solved_ = false;  // a solve has succeeded (instants then start at the prediction)
  bool last_converged_ = false;  // the last RunPasses ended with every delta within the rule
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_LIVE_INTERNAL_ORIENTATION_RECURSION_H_
