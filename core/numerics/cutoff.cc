// Cutoff <-> weight mapping with gain 1/2 at the cutoff (the zero-lag Butterworth convention).
#include "core/numerics/cutoff.h"

#include <cmath>

namespace posefair {
namespace {

constexpr double kPi = 3.14159265358979323846;

// 2 - 2 cos(2 pi f h) = 4 sin^2(pi f h): the squared magnitude of the second-difference symbol.
double Symbol(double h, double f) {
  const double s = std::sin(kPi * f * h);
  return 4 * s * s;
}

}  // namespace

double SmootherGain(double weight, double h, double frequency_hz) {
  const double s = Symbol(h, frequency_hz);
  return 1.0 / (1.0 + weight / (h * h * h * h) * s * s);
}

double WeightFromCutoff(double cutoff_hz, double h) {
  const double s = Symbol(h, cutoff_hz);
  return h * h * h * h / (s * s);
}

double CutoffFromWeight(double weight, double h) {
  const double nyquist = 0.5 / h;
  if (!(weight > 0)) return nyquist;
  // Gain 1/2 where symbol = h^2 / sqrt(weight), i.e. sin(pi f h) = h / (2 weight^(1/4)).
  const double s = h / (2 * std::sqrt(std::sqrt(weight)));
  if (s >= 1) return nyquist;
  return std::asin(s) / (kPi * h);
}

}  // namespace posefair
