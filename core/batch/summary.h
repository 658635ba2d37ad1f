// What the smoother reports per track and per curve (the Summary half of the Ceres-like pair):
// the objective's terms before and after, how the solver ended, and the corrections it made.
#ifndef POSEFAIR_CORE_BATCH_SUMMARY_H_
#define POSEFAIR_CORE_BATCH_SUMMARY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "core/batch/options.h"

namespace posefair {

// Why a curve's solve stopped (Ceres' TerminationType, for this solver's rules).
enum class TerminationType {
  // The stopping rule was met: |grad| <= tolerance x |grad at the start| (or the rounding
  // floor of a warm start), or the direct position solve factored. The only success.
  kConvergence,
  // max_iterations were used up before the rule was met; the output is the last accepted
  // iterate, finite and no worse than the input.
  kMaxIterations,
  // No step lowers the objective at working precision: Levenberg-Marquardt damping grew past
  // its bound, or gradient descent's backtracking found no decrease.
  kNoProgress,
  // SmoothingOptions::cancelled said so between iterations. The call then ends with the
  // CANCELLED status; the type names it for reports of a call that did not finish.
  kCancelled,
};

// "CONVERGENCE", "MAX_ITERATIONS", "NO_PROGRESS", "CANCELLED": the names the wire and the
// CLI's report use.
const char* TerminationTypeName(TerminationType type);

// Where a curve's weight came from.
enum class WeightChoice {
  // alpha/beta or the cutoff named in the options.
  kNamed,
  // Nothing named, but too few instants for GCV (kMinAutomaticInstants; short pieces between
  // tracking losses, mostly): the default cutoff's weight (kDefaultCutoffHz).
  kDefault,
  // Chosen from the data by GCV (automatic).
  kAutomatic,
};

// Whether an automatic choice sits at an end of GCV's search range, where the criterion was
// still falling: the data asks for more (kLowestCutoff) or less (kHighestCutoff) smoothing
// than the range allows, so the choice is a bound, not an optimum.
enum class SearchBound {
  kNone,
  kLowestCutoff,
  kHighestCutoff,
};

// "NAMED", "DEFAULT", "AUTOMATIC" and "NONE", "LOWEST_CUTOFF", "HIGHEST_CUTOFF".
const char* WeightChoiceName(WeightChoice choice);
const char* SearchBoundName(SearchBound bound);

struct CurveSummary {
  // False when the track has no such curve; then every other field is zero.
  bool present = false;
  // D at the output: eq. (20) in m^2 for positions, eq. (21) in rad^2 for orientations.
  double distance = 0;
  // E at the input (gaps filled by interpolation, so it is defined) and at the output,
  // eq. (16) in m^2/s^4 or eq. (19) in rad^2/s^4.
  double energy_before = 0;
  double energy_after = 0;
  // D + alpha E (or D + beta E) at the output.
  double objective = 0;
  // |grad| of the objective at the output (over right perturbations for orientations).
  double gradient_norm = 0;
  // Solver iterations (1 for the direct position solve; 0 when nothing needed solving).
  int iterations = 0;
  // The stopping rule was met: for iterative solvers the relative gradient reached the
  // tolerance; for the direct position solve the factorisation succeeded. Class invariant:
  // converged == (termination == kConvergence) for a present curve.
  bool converged = false;
  // Why the solve stopped, and one line saying it with the numbers (e.g. "relative gradient
  // 3.1e-11 <= tolerance 1e-10 after 4 iterations"). Of the piece that stopped worst when a
  // track was split at gaps.
  TerminationType termination = TerminationType::kConvergence;
  std::string termination_message;
  // Root mean square and maximum of |output - input| over frames with positive weight, in m or
  // rad.
  double rms_correction = 0;
  double max_correction = 0;
  // alpha or beta actually used (s^4) and the cutoff in Hz it corresponds to at the median step.
  double smoothing_weight = 0;
  double cutoff_hz = 0;
  // Where the weight came from (of the longest piece when the track was split), and how many
  // pieces of a split track got the default cutoff for being too short for GCV.
  WeightChoice weight_choice = WeightChoice::kNamed;
  int64_t default_pieces = 0;
  // Automatic choices only: GCV's search range as cutoffs (Hz) and whether the choice sits at
  // one of its ends.
  double search_lowest_cutoff_hz = 0;
  double search_highest_cutoff_hz = 0;
  SearchBound search_bound = SearchBound::kNone;
  // The weight was chosen by GCV (weight_choice == kAutomatic); its score V = N RSS / (N - T)^2 and T, the hat matrix's
  // trace (effective parameters over the 3 axes), at the choice.
  bool automatic = false;
  double gcv_score = 0;
  double effective_parameters = 0;
  // The distance's loss, the noise scale sigma it used (m or rad), the frames it treated as
  // outliers (weight at least halved) and the first kMaxListedOutliers of them (track frame
  // indices, ascending).
  RobustLoss robust_loss = RobustLoss::kNone;
  double robust_scale = 0;
  // The residual length (m or rad) beyond which a frame counts as an outlier under that loss
  // and scale (0: none can be): the one rule, so a plot marks the frames the solve judged.
  double outlier_threshold = 0;
  int64_t outliers = 0;
  std::vector<int64_t> first_outliers;
  // Rounds of choose-weight / reweight / solve (1 for a plain solve).
  int rounds = 0;
  // Wall time of this curve's fairing (every round and piece), seconds.
  double solve_seconds = 0;
};

inline constexpr int kMaxListedOutliers = 10;

struct TrackSummary {
  CurveSummary position;
  CurveSummary orientation;
  int64_t frames = 0;
  // Distinct times (frames at one time are measurements of one instant).
  int64_t instants = 0;
  // Frames whose input quaternion lies in the opposite hemisphere from the previous frame's.
  int64_t input_sign_flips = 0;
  // Pieces smoothed on their own after splitting at gaps longer than max_gap_seconds (1: no
  // split), and the frames inside those gaps (held at the nearer piece's end).
  int64_t pieces = 0;
  int64_t unbridged_frames = 0;
  // The median time between successive instants, in the track's unit of time (seconds): the
  // step the cutoffs and the default mode's search range are read against. 0 with one instant.
  double median_step_seconds = 0;
  double solve_seconds = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_SUMMARY_H_
