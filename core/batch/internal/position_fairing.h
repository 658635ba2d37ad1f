// The exact minimiser of eq. (22): (W + alpha D2^T D2) P* = W P, one SPD pentadiagonal system
// shared by x, y and z, solved by banded LDL^T in O(n) time and memory.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_POSITION_FAIRING_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_POSITION_FAIRING_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/batch/internal/position_objective.h"

namespace posefair {

// Writes the minimiser into x (3 per instant). Instants with fixed[j] != 0 (fixed may be empty)
// keep the value x holds on entry and act as boundary conditions. With alpha = 0 observed
// instants get their weighted mean and missing ones the minimum-energy fill between them (the
// alpha -> 0 limit). Needs two observed or fixed instants when some instant is missing, and
// one otherwise; callers check (smoother.cc). O(m) work; O(1) extra memory for uniform steps
// and weights, 24 bytes per instant otherwise.
absl::Status SolvePositionsExact(const PositionProblem& problem, absl::Span<const uint8_t> fixed,
                                 absl::Span<double> x);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_POSITION_FAIRING_H_
