// The cutoff-frequency view of alpha and beta (docs/method.md, "Cutoff frequency instead of
// alpha/beta"): in the interior, with step h, eq. (22) is a zero-phase filter of known gain.
#ifndef POSEFAIR_CORE_NUMERICS_CUTOFF_H_
#define POSEFAIR_CORE_NUMERICS_CUTOFF_H_

namespace posefair {

// Gain H(f) = 1 / (1 + (weight/h^4) (2 - 2 cos(2 pi f h))^2) of the interior smoother.
double SmootherGain(double weight, double h, double frequency_hz);

// The weight (alpha or beta, s^4) whose gain is 1/2 at cutoff_hz: h^4 / (2 - 2cos(2 pi f h))^2,
// evaluated as h^4 / (4 sin^2(pi f h))^2 to avoid cancellation. Requires 0 < f < 1/(2h).
double WeightFromCutoff(double cutoff_hz, double h);

// Inverse of WeightFromCutoff; the Nyquist frequency 1/(2h) for weights too small to reach
// gain 1/2 below it (including 0).
double CutoffFromWeight(double weight, double h);

}  // namespace posefair

#endif  // POSEFAIR_CORE_NUMERICS_CUTOFF_H_
