// Starting curves for the solvers and for "energy before": the input per instant, with
// missing instants (all weights 0) interpolated from their observed neighbours in time.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_INITIAL_GUESS_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_INITIAL_GUESS_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"
#include "core/batch/internal/position_objective.h"
#include "core/numerics/internal/timeline.h"

namespace posefair {

// 1 for instants with a frame of positive weight, 0 for missing instants.
std::vector<uint8_t> ObservedInstants(const Timeline& timeline, absl::Span<const double> weight);

// x (3 per instant): the weighted mean of each instant's frames; missing instants linearly
// interpolated in time, held constant beyond the first and last observed instant. Needs one
// observed instant.
void InitialPositions(const PositionProblem& problem, absl::Span<double> x);

// x (4 per instant, unit): each instant's frame, or the weighted geodesic mean of its frames
// (D's optimum there), missing instants slerped in time (shortest path), held constant beyond
// the ends. Needs one observed instant.
void InitialOrientations(const OrientationProblem& problem, absl::Span<double> x);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_INITIAL_GUESS_H_
