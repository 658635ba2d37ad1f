// Seeded live tracks for the recursions' tests, and the naive reference they are held to: a
// batch solve of every frame received so far.
#ifndef POSEFAIR_TESTS_CORE_LIVE_RECURSION_CASES_H_
#define POSEFAIR_TESTS_CORE_LIVE_RECURSION_CASES_H_

#include <optional>
#include <random>
#include <string>
#include <vector>

#include "core/batch/smoother.h"
#include "tests/support/test_support.h"

namespace posefair::testing {

enum class Steps { kUniform, kJittered };

struct RecursionCase {
  std::string name;
  Curve curve;  // frames in arrival order; equal times are one instant
};

// A fast synthetic motion (turns of ~1 rad/s, 2 mm / 0.5 deg noise) of n frames at 128 Hz
// (exact in binary), with steps jittered by up to +-40% if asked, gaps of 12 and 48 missing
// frames (open ends at the arrivals within them), 5% scattered missing ones, every 17th frame
// a second measurement of its instant, and every 7th quaternion's sign flipped.
inline RecursionCase MakeRecursionCase(unsigned seed, Steps steps, int n = 240) {
  constexpr double kStep = 1.0 / 128;
  RecursionCase c;
  c.name = std::string(steps == Steps::kUniform ? "uniform" : "jittered") + "/seed " +
           std::to_string(seed);
  Curve base = SyntheticCurve(n, 4 * kStep);  // four times the pace
  AddNoise(base, seed, 0.002, 0.5 / 57.29577951308232);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4), u(0, 1);
  double t = 0;
  Curve& out = c.curve;
  for (int k = 0; k < n; ++k) {
    if (k > 0) t += steps == Steps::kUniform ? kStep : kStep * (1 + jitter(rng));
    const int copies = k % 17 == 5 ? 2 : 1;
    for (int r = 0; r < copies; ++r) {
      out.time.push_back(t);
      for (int d = 0; d < 3; ++d) out.position.push_back(base.position[3 * k + d] + 0.001 * r);
      Quat q = base.q(k) * Exp(Vec3(0.002 * r, 0, 0));
      if ((k + r) % 7 == 3) q.coeffs() = -q.coeffs();
      out.orientation.insert(out.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
      const bool missing =
          (k >= 60 && k < 72) || (k >= 150 && k < 198) || u(rng) < 0.05 || k == 1;
      out.weight.push_back(missing ? 0.0 : 1.0 + 0.5 * u(rng));
    }
  }
  return c;
}

// Calls check(case, cutoff_hz) for each seeded case the recursions are held to: three seeds,
// uniform and jittered steps, cutoffs of 1, 4 and 12 Hz at 128 Hz.
template <typename Check>
void ForEachRecursionCase(Check check) {
  for (unsigned seed : {1u, 2u, 3u}) {
    for (Steps steps : {Steps::kUniform, Steps::kJittered}) {
      for (double cutoff : {1.0, 4.0, 12.0}) check(MakeRecursionCase(seed, steps), cutoff);
    }
  }
}

// The batch optimum of frames [0, frames) of c with the named weights (least squares, split
// at gaps longer than max_gap_seconds if given): what the exact fixed-lag estimate must equal
// at every instant.
inline Curve BatchOfFramesSoFar(const Curve& c, size_t frames, double alpha, double beta,
                                std::optional<double> max_gap_seconds = std::nullopt) {
  SmoothingOptions o;
  o.alpha = alpha;
  o.beta = beta;
  o.max_gap_seconds = max_gap_seconds;
  o.tolerance = 1e-14;
  return Smooth(Frames(c, 0, frames), o);
}

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_CORE_LIVE_RECURSION_CASES_H_
