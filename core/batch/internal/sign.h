// Quaternion sign conventions along a track: q and -q are one rotation, so the output's signs
// are a choice (docs/method.md, "Output sign"), and the input's sign flips are worth reporting.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_SIGN_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_SIGN_H_

#include <cstdint>

#include "absl/types/span.h"
#include "core/batch/options.h"

namespace posefair {

// Re-signs `out` (4 per frame) in place: continuous (first w >= 0, then each in the previous
// one's hemisphere) or matching `in` frame by frame where in is usable (weight > 0), continuous
// across missing frames.
void ApplyOutputSign(OutputSign mode, absl::Span<const double> in, absl::Span<const double> weight,
                     absl::Span<double> out);

// The same rule for one output quaternion q (w, x, y, z): `input` is its usable input or
// nullptr (missing), `previous` the previous output or nullptr (first frame). Streams sign each
// frame as they emit it.
void SignOutput(OutputSign mode, const double* input, const double* previous, double* q);

// Frames k whose input quaternion has a negative dot product with frame k-1's (both with
// weight > 0).
int64_t CountSignFlips(absl::Span<const double> in, absl::Span<const double> weight);

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_SIGN_H_
