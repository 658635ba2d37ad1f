// Seeded tracker noise and glitches on packed pose columns, shared by the live benchmark and the
// tests that rerun its cases: the same seeds give the same frames in both.
#ifndef POSEFAIR_TESTS_SUPPORT_SEEDED_CORRUPTION_H_
#define POSEFAIR_TESTS_SUPPORT_SEEDED_CORRUPTION_H_

#include <cstddef>
#include <random>
#include <vector>

#include "core/numerics/quaternion.h"

namespace posefair::testing {

// Gaussian noise frame by frame (seed 2026): sigma_m per position axis, then sigma_rad per axis
// of a rotation applied on the right. position: 3 per frame, orientation: 4 (w, x, y, z).
inline void AddFrameNoise(std::vector<double>& position, std::vector<double>& orientation,
                          double sigma_m, double sigma_rad) {
  std::mt19937 rng(2026);
  std::normal_distribution<double> pos(0, sigma_m), ang(0, sigma_rad);
  for (size_t k = 0; 4 * k < orientation.size(); ++k) {
    for (int d = 0; d < 3; ++d) position[3 * k + d] += pos(rng);
    const Vec3 turn(ang(rng), ang(rng), ang(rng));
    StoreQuat(LoadQuat(&orientation[4 * k]).normalized() * Exp(turn), &orientation[4 * k]);
  }
}

// 1% glitch frames (seed 31) after the first tenth: each moved 5 cm and turned 20 degrees, in
// one random direction.
inline void AddGlitches(std::vector<double>& position, std::vector<double>& orientation) {
  const size_t frames = orientation.size() / 4;
  std::mt19937 rng(31);
  std::uniform_int_distribution<size_t> pick(frames / 10, frames - 1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (size_t g = 0; g < frames / 100; ++g) {
    const size_t k = pick(rng);
    const Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
    for (int d = 0; d < 3; ++d) position[3 * k + d] += 0.05 * dir[d];
    StoreQuat(LoadQuat(&orientation[4 * k]) * Exp((20 * 3.14159265358979323846 / 180) * dir),
              &orientation[4 * k]);
  }
}

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_SEEDED_CORRUPTION_H_
