// A start for the orientation solver next to eq. (23)'s optimum: the linear smoothing of the
// sign-aligned data quaternions in R^4 (the chordal metric), projected back onto the sphere.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_CHORDAL_START_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_CHORDAL_START_H_

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/batch/internal/orientation_objective.h"

namespace posefair {

// Writes into x (4 per instant) the minimiser of
//   sum_k w_k |z_{j(k)} - s_k q_k / |q_k||^2 + beta |D2 z|^2,   z_j in R^4,
// eq. (22)'s objective on the data quaternions q_k, each with the sign s_k that puts it in the
// hemisphere of `hemisphere` at its instant (a curve of unit quaternions, 4 per instant, whose
// signs are first made continuous along the curve), then z_j / |z_j| with the sign of
// hemisphere_j. An instant whose |z_j| is below kMinChordNorm (data that cancels out) keeps
// hemisphere_j.
//
// A stiff weight fits nearly a straight line in R^4, and a turn whose quaternion arc within a
// cutoff period is long (on a 20 s steady turn of 1 rad/s at 100 Hz and 0.03 Hz) is cut through
// the middle of the sphere: |z| fell to 0.07 and z / |z| was no start (the solve from it ended
// in a local minimum 1 rad off, and the default mode with it). So where some |z_j| is below
// kFollowingChordNorm, the chord is taken at a softer weight, kSofterChordFactor at a time (at
// most kMaxSofterChords times), nearer the data; the solver goes on from there at beta.
//
// Why it is close: for unit a, b with a.b > 0, |log(a^-1 b)| = 2 |a - b| (1 + O(|a - b|^2)),
// and the relative rotations' divided differences are 2 D2 of the quaternions to the same order
// plus terms of the curve's own turn per step, squared; so G(z / |z|) is 4 times this objective
// up to those terms. There is no tangent frame to turn with the curve (a per-axis model of H in
// tangent coordinates errs by beta/h^4 times the turn per step, which made such model steps
// useless at stiff weights). The error grows with the strength and the turn per step: on a
// curve turning at ~1 rad/s with 0.5 degree of noise (chordal_start_test) it is 1e-7 rad at
// 1 kHz and alpha/h^4 = 1e3, 2e-6 at 1e5, 5e-5 at 1e7 (a ~1 Hz cutoff), and 4e-5 at 100 Hz
// and 1e3; the data are 9e-3 rad off. On the core benchmark's 1e6 frames one Gauss-Newton
// step from it meets the 1e-10 rule at every strength.
//
// FailedPrecondition where the band is not positive definite (e.g. fewer than two observed
// instants); x is then partly written.
absl::Status ChordalStart(const OrientationProblem& problem, absl::Span<const double> hemisphere,
                          absl::Span<double> x);

inline constexpr double kMinChordNorm = 1e-3;
inline constexpr double kFollowingChordNorm = 0.5;
inline constexpr double kSofterChordFactor = 16;  // a cutoff twice as high
inline constexpr int kMaxSofterChords = 8;

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_CHORDAL_START_H_
