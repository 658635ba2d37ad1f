// Test helpers: data paths from the environment ctest sets, noise, quality measures.
#include "tests/support/test_support.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "client/trajectory_file.h"
#include "core/batch/smoother.h"
#include "gtest/gtest.h"

namespace posefair::testing {

std::string SharedDataPath(const std::string& name) {
  const char* dir = std::getenv("POSEFAIR_SHARED_DATA");
  const std::string path =
      (dir != nullptr ? std::string(dir) : std::string(POSEFAIR_SOURCE_DIR) + "/../shared/data") +
      "/" + name;
  return std::ifstream(path).good() ? path : "";
}

std::string BundledDataPath(const std::string& name) {
  return std::string(POSEFAIR_SOURCE_DIR) + "/data/" + name;
}

Curve LoadTum(const std::string& path) {
  absl::StatusOr<TrajectoryFile> t = ReadTrajectoryFile(path, FileFormat::kTum);
  EXPECT_TRUE(t.ok()) << t.status();
  Curve c;
  if (!t.ok()) return c;
  c.time = t->time;
  c.position = t->position;
  c.orientation = t->orientation;
  return c;
}

Curve FreiburgXyz() {
  const std::string shared = SharedDataPath("freiburg1_xyz-groundtruth.txt");
  return LoadTum(shared.empty() ? BundledDataPath("freiburg1_xyz-groundtruth.txt") : shared);
}

Curve SyntheticCurve(int n, double h, bool position, bool orientation) {
  Curve c;
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    c.time.push_back(t);
    if (position) {
      c.position.insert(c.position.end(),
                        {0.3 * std::sin(1.1 * t) + 0.05 * t, 0.2 * std::cos(0.7 * t),
                         1.5 + 0.1 * std::sin(2.3 * t + 0.4)});
    }
    if (orientation) {
      const Vec3 v(0.8 * std::sin(0.9 * t), 0.5 * std::cos(1.3 * t) - 0.2, 0.6 * t);
      const Quat q = Exp(Vec3(0.3, -0.2, 0.1)) * Exp(v);
      c.orientation.insert(c.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
    }
  }
  return c;
}

Curve SteadyTurn(int n, double h, double tilt, double rate, double noise_rad, unsigned seed,
                 Curve* truth) {
  Curve turn = SyntheticCurve(n, h, false, true);
  if (truth) *truth = turn;
  std::mt19937 rng(seed);
  std::normal_distribution<double> heading(0, noise_rad);
  for (size_t k = 0; k < turn.frames(); ++k) {
    const double t = turn.time[k];
    if (truth) StoreQuat(Exp(Vec3(tilt * t, 0, rate * t)), &truth->orientation[4 * k]);
    StoreQuat(Exp(Vec3(tilt * t, 0, rate * t + heading(rng))), &turn.orientation[4 * k]);
  }
  return turn;
}

void AddNoise(Curve& c, unsigned seed, double sigma_m, double sigma_rad) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> pos(0, sigma_m), ang(0, sigma_rad);
  for (double& v : c.position) v += pos(rng);
  for (size_t k = 0; k < c.orientation.size() / 4; ++k) {
    const Quat q = c.q(k) * Exp(Vec3(ang(rng), ang(rng), ang(rng)));
    StoreQuat(q, &c.orientation[4 * k]);
  }
}

Curve Smooth(const Curve& c, const SmoothingOptions& options, TrackSummary* summary) {
  Curve out = c;
  absl::StatusOr<TrackSummary> s = SmoothTrack(
      c.view(), options,
      TrackOutput{absl::MakeSpan(out.position), absl::MakeSpan(out.orientation)});
  EXPECT_TRUE(s.ok()) << s.status();
  if (s.ok() && summary != nullptr) *summary = *s;
  return out;
}

Curve Frames(const Curve& c, size_t begin, size_t end) {
  Curve out;
  out.time.assign(c.time.begin() + begin, c.time.begin() + end);
  if (!c.position.empty()) {
    out.position.assign(c.position.begin() + 3 * begin, c.position.begin() + 3 * end);
  }
  if (!c.orientation.empty()) {
    out.orientation.assign(c.orientation.begin() + 4 * begin, c.orientation.begin() + 4 * end);
  }
  if (!c.weight.empty()) out.weight.assign(c.weight.begin() + begin, c.weight.begin() + end);
  return out;
}

StreamFrame FrameOf(const Curve& c, size_t k) {
  StreamFrame f;
  f.time = c.time[k];
  f.weight = c.weight.empty() ? 1.0 : c.weight[k];
  if (!c.position.empty()) std::copy_n(&c.position[3 * k], 3, f.position.data());
  if (!c.orientation.empty()) std::copy_n(&c.orientation[4 * k], 4, f.orientation.data());
  return f;
}

Curve RunStream(StreamSmoother& smoother, const Curve& c, const std::vector<size_t>& arrivals) {
  Curve out = c;
  std::vector<StreamFrame> frames;
  for (size_t k = 0, a = 0; k < c.frames(); ++a) {
    const size_t n = arrivals.empty() ? 1 : std::min(arrivals[a % arrivals.size()], c.frames() - k);
    std::vector<StreamFrame> arrival;
    for (size_t i = 0; i < n; ++i) arrival.push_back(FrameOf(c, k + i));
    const absl::Status s = arrivals.empty() ? smoother.Push(arrival[0], frames)
                                            : smoother.Push(absl::MakeConstSpan(arrival), frames);
    EXPECT_TRUE(s.ok()) << s;
    if (!s.ok()) return out;
    k += n;
  }
  const absl::Status s = smoother.Flush(frames);
  EXPECT_TRUE(s.ok()) << s;
  EXPECT_EQ(frames.size(), c.frames());
  EXPECT_EQ(smoother.pending(), 0);
  for (size_t k = 0; k < std::min(frames.size(), c.frames()); ++k) {
    EXPECT_EQ(frames[k].time, c.time[k]) << "frame " << k;  // own time, in order
    if (!c.position.empty()) std::copy_n(frames[k].position.data(), 3, &out.position[3 * k]);
    if (!c.orientation.empty()) std::copy_n(frames[k].orientation.data(), 4, &out.orientation[4 * k]);
  }
  return out;
}

double PositionRmse(const Curve& a, const Curve& b) {
  double s = 0;
  for (size_t i = 0; i < a.position.size(); ++i) {
    const double d = a.position[i] - b.position[i];
    s += d * d;
  }
  return std::sqrt(s / a.frames());
}

double AngleRms(const Curve& a, const Curve& b) {
  double s = 0;
  for (size_t k = 0; k < a.frames(); ++k) {
    const double d = AngleBetween(a.q(k), b.q(k));
    s += d * d;
  }
  return std::sqrt(s / a.frames());
}

Quat RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  return Quat(g(rng), g(rng), g(rng), g(rng)).normalized();
}

}  // namespace posefair::testing
