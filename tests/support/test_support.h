// Helpers shared by the tests: synthetic and real curves, seeded noise, quality measures
// (method.md) and a checked call of the smoother.
#ifndef POSEFAIR_TESTS_SUPPORT_TEST_SUPPORT_H_
#define POSEFAIR_TESTS_SUPPORT_TEST_SUPPORT_H_

#include <random>
#include <string>
#include <vector>

#include "core/batch/options.h"
#include "core/numerics/quaternion.h"
#include "core/live/stream_smoother.h"
#include "core/batch/summary.h"
#include "core/batch/track.h"

namespace posefair::testing {

struct Curve {
  std::vector<double> time;
  std::vector<double> position;     // 3 per frame or empty
  std::vector<double> orientation;  // 4 per frame (w, x, y, z) or empty
  std::vector<double> weight;       // 1 per frame or empty

  size_t frames() const { return time.size(); }
  TrackView view() const { return TrackView{time, position, orientation, weight, {}}; }
  Quat q(size_t k) const { return LoadQuat(&orientation[4 * k]); }
};

// ../shared/data/NAME beside the repository (or in $POSEFAIR_SHARED_DATA), or "" when absent.
std::string SharedDataPath(const std::string& name);
// data/NAME in the repository (always present).
std::string BundledDataPath(const std::string& name);
// Reads a TUM file; fails the calling test on error.
Curve LoadTum(const std::string& path);

// freiburg1_xyz ground truth (3000 frames): ../shared/data's copy, else the bundled one (the
// same file).
Curve FreiburgXyz();

// A smooth synthetic motion of n frames at step h: positions in metres, rotations of a few
// radians in total, both with curvature everywhere.
Curve SyntheticCurve(int n, double h, bool position = true, bool orientation = true);

// A steady turn with heading noise, orientations only, n frames at step h: exp((tilt t, 0,
// rate t + noise)), noise ~ N(0, noise_rad) drawn once a frame from `seed`; the noise-free turn
// into *truth when given. The curve the default mode's stiffest choices are made on.
Curve SteadyTurn(int n, double h, double tilt, double rate, double noise_rad, unsigned seed,
                 Curve* truth = nullptr);

// Gaussian noise: sigma_m per position component, and a rotation vector with sigma_rad per
// component applied on the right.
void AddNoise(Curve& c, unsigned seed, double sigma_m, double sigma_rad);

// Smooths c with the core, failing the test on error; summary optional.
Curve Smooth(const Curve& c, const SmoothingOptions& options, TrackSummary* summary = nullptr);

// The frames of `c` from index `begin` to `end` (exclusive).
Curve Frames(const Curve& c, size_t begin, size_t end);

// Frame k of c as a live frame.
StreamFrame FrameOf(const Curve& c, size_t k);
// Pushes every frame of c, flushes, and returns what came out as a curve; fails the test on an
// error, a lost or duplicated frame, or a frame out of order or with another time. Frames
// arrive one by one, or in groups of arrivals[0], arrivals[1], ... (cyclically).
Curve RunStream(StreamSmoother& smoother, const Curve& c, const std::vector<size_t>& arrivals = {});

double PositionRmse(const Curve& a, const Curve& b);
double AngleRms(const Curve& a, const Curve& b);  // radians

Quat RandomRotation(std::mt19937& rng);

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_TEST_SUPPORT_H_
