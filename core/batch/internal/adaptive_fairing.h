// One curve faired with a weight chosen from the data (GCV) and/or a robust distance (IRLS):
// rounds of choose-weight, reweight frames, exact solve, until both settle.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_ADAPTIVE_FAIRING_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_ADAPTIVE_FAIRING_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/batch/internal/position_objective.h"
#include "core/batch/internal/robust_loss.h"
#include "core/batch/internal/solver_report.h"
#include "core/batch/options.h"
#include "core/batch/summary.h"

namespace posefair {

struct AdaptivePlan {
  // Choose alpha/beta by GCV; otherwise the problem's weight is used throughout.
  bool automatic = false;
  RobustLoss loss = RobustLoss::kNone;
  // Median step of the timeline: sets the GCV search range (cutoffs 0.02 Hz to 0.9 Nyquist).
  double median_step = 0;
  // The robust loss's noise scale is at least this (m or rad; SmoothingOptions' resolution).
  double scale_floor = 0;
  // Instants held where x has them on entry (empty: none). GCV chooses the weight as if none
  // were held (the constraints pin a few keys, not the noise level); every solve keeps them.
  absl::Span<const uint8_t> fixed;
  // Rounds of reweighting and re-choosing at most (each one exact solve).
  int max_rounds = 8;
};

struct AdaptiveFit {
  SolverReport report;              // the last solve (its D with the last robust weights)
  double weight = 0;                // alpha or beta of the last solve
  double gcv_score = 0;             // at that weight (0 when not automatic)
  double effective_parameters = 0;  // trace of the hat matrix, summed over the 3 axes
  double robust_scale = 0;          // sigma of the last reweighting (m or rad; 0 without one)
  std::vector<int64_t> outliers;    // frames (of the problem) whose weight was at least halved
  int rounds = 0;
  // Automatic plans: the search range as cutoffs (Hz) and whether the weight sits at an end.
  double lowest_cutoff_hz = 0;
  double highest_cutoff_hz = 0;
  SearchBound search_bound = SearchBound::kNone;
};

// problem.alpha is the start (and, without automatic, the weight); x as for
// FairPositionInstants (start on entry, result on return). Needs m >= 3 and the problem
// determined.
absl::StatusOr<AdaptiveFit> FairPositionsAdaptive(const PositionProblem& problem,
                                                  const AdaptivePlan& plan, Method method,
                                                  const SolverControl& control,
                                                  absl::Span<double> x);

// The same for orientations; GCV works on eq. (23) linearised at each round's iterate.
absl::StatusOr<AdaptiveFit> FairOrientationsAdaptive(const OrientationProblem& problem,
                                                     const AdaptivePlan& plan, Method method,
                                                     const SolverControl& control,
                                                     absl::Span<double> x);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_ADAPTIVE_FAIRING_H_
