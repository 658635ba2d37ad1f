// Scenario generation, the Butterworth baseline and the cutoff scans of the fidelity table.
#include "bench/fidelity.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "absl/status/status.h"
#include "client/trajectory_file.h"
#include "core/batch/smoother.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/quaternion.h"

namespace posefair::fidelity {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Vec3 v(n(rng), n(rng), n(rng));
  return v.normalized();
}


}  // namespace

double MedianStep(const std::vector<double>& t) {
  std::vector<double> steps;
  for (size_t k = 1; k < t.size(); ++k) {
    if (t[k] > t[k - 1]) steps.push_back(t[k] - t[k - 1]);
  }
  if (steps.empty()) return 0;
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  return steps[steps.size() / 2];
}

// Zero-phase second-order Butterworth over one column of `values` (stride `stride`, n rows),
// bilinear transform with prewarping. Forward and backward square the gain, so the design's
// own -3 dB point (gain 1/sqrt(2)) is where the two-way gain is 1/2: posefair's convention.
void FiltFilt(double* values, int64_t stride, int64_t n, double cutoff_hz, double h) {
  if (n < 3) return;
  const double k = std::tan(kPi * std::min(cutoff_hz * h, 0.49));
  const double norm = 1 / (1 + std::sqrt(2.0) * k + k * k);
  const double b0 = k * k * norm, b1 = 2 * b0, b2 = b0;
  const double a1 = 2 * (k * k - 1) * norm, a2 = (1 - std::sqrt(2.0) * k + k * k) * norm;
  const int64_t pad =
      std::min<int64_t>(n - 1, std::max<int64_t>(9, std::llround(1 / (cutoff_hz * h))));
  std::vector<double> x(n + 2 * pad);
  for (int64_t i = 0; i < n; ++i) x[pad + i] = values[i * stride];
  for (int64_t i = 1; i <= pad; ++i) {
    x[pad - i] = 2 * x[pad] - x[pad + i];  // odd reflection
    x[pad + n - 1 + i] = 2 * x[pad + n - 1] - x[pad + n - 1 - i];
  }
  auto pass = [&](std::vector<double>& v) {
    // Transposed direct form II, started in the steady state of the first value.
    double z1 = (1 - b0) * v[0], z2 = (b2 - a2) * v[0];
    for (double& e : v) {
      const double in = e;
      const double out = b0 * in + z1;
      z1 = b1 * in - a1 * out + z2;
      z2 = b2 * in - a2 * out;
      e = out;
    }
  };
  pass(x);
  std::reverse(x.begin(), x.end());
  pass(x);
  std::reverse(x.begin(), x.end());
  for (int64_t i = 0; i < n; ++i) values[i * stride] = x[pad + i];
}

std::vector<double> ScanCutoffs(double h, int points) {
  const double lo = std::min(0.2, 0.01 / h), hi = 0.9 * 0.5 / h;
  std::vector<double> out;
  for (int i = 0; i < points; ++i) {
    out.push_back(lo * std::pow(hi / lo, points > 1 ? i / double(points - 1) : 0.0));
  }
  return out;
}

namespace {

// A parsed file's columns as a motion (every frame observed).
absl::StatusOr<Motion> MotionOf(absl::StatusOr<TrajectoryFile> file) {
  if (!file.ok()) return file.status();
  Motion m;
  m.time = std::move(file->time);
  m.position = std::move(file->position);
  m.orientation = std::move(file->orientation);
  return m;
}

}  // namespace

absl::StatusOr<Motion> LoadMotion(const std::string& path) {
  return MotionOf(ReadTrajectoryFile(path));
}

Motion VehicleTrack(double rate_hz, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0, 2 * kPi);
  const double p1 = phase(rng), p2 = phase(rng), p3 = phase(rng);
  Motion m;
  constexpr int kSubsteps = 50;  // integration steps per frame
  const double dt = 1 / (rate_hz * kSubsteps);
  double x = 0, y = 0, z = 0, heading = 0, t = 0;
  for (int k = 0; k < frames; ++k) {
    const double pitch = 0.03 * std::sin(0.021 * t + p3);
    m.time.push_back(t);
    m.position.insert(m.position.end(), {x, y, z});
    const Quat q = Quat(Eigen::AngleAxisd(heading, Vec3::UnitZ())) *
                   Quat(Eigen::AngleAxisd(-pitch, Vec3::UnitY()));
    m.orientation.insert(m.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
    for (int i = 0; i < kSubsteps; ++i, t += dt) {
      const double speed = 10 + 3 * std::sin(0.05 * t + p1);
      const double yaw_rate = 0.1 * std::sin(0.03 * t + p2) + 0.05 * std::sin(0.011 * t + 1);
      const double slope = 0.03 * std::sin(0.021 * t + p3);
      heading += yaw_rate * dt;
      x += speed * std::cos(heading) * dt;
      y += speed * std::sin(heading) * dt;
      z += speed * slope * dt;
    }
  }
  return m;
}

Motion Turntable(double rate_hz, int frames, double spin) {
  Motion m;
  for (int k = 0; k < frames; ++k) {
    const double t = k / rate_hz, a = spin * t;
    m.time.push_back(t);
    m.position.insert(m.position.end(), {0.3 * std::cos(a), 0.3 * std::sin(a), 1.0});
    const Quat q(Eigen::AngleAxisd(a, Vec3::UnitZ()));
    m.orientation.insert(m.orientation.end(), {q.w(), q.x(), q.y(), q.z()});
  }
  return m;
}

absl::StatusOr<Motion> ThroughKittiFile(const Motion& m, double rate_hz) {
  std::string text;
  for (size_t k = 0; k < m.frames(); ++k) {
    double r[9];
    RotationMatrixFromQuaternion(&m.orientation[4 * k], r);
    const double* p = &m.position[3 * k];
    char line[512];
    std::snprintf(line, sizeof line,
                  "%.9e %.9e %.9e %.9e %.9e %.9e %.9e %.9e %.9e %.9e %.9e %.9e\n", r[0], r[1], r[2],
                  p[0], r[3], r[4], r[5], p[1], r[6], r[7], r[8], p[2]);
    text += line;
  }
  return MotionOf(ParseTrajectory(text, FileFormat::kKitti, {{}, rate_hz}));
}

const char* ScenarioName(Scenario s) {
  switch (s) {
    case Scenario::kNoise:
      return "noise";
    case Scenario::kGlitches:
      return "noise+glitches";
    case Scenario::kGaps:
      return "noise+glitches+gaps";
  }
  return "?";
}

Motion Corrupt(const Motion& truth, Scenario scenario, unsigned seed,
               std::vector<uint8_t>* in_gap) {
  Motion m = truth;
  std::mt19937 rng(seed);
  std::normal_distribution<double> pos(0, 0.002), ang(0, 0.5 * kPi / 180);
  const size_t n = m.frames();
  for (size_t k = 0; k < n; ++k) {
    for (int d = 0; d < 3; ++d) m.position[3 * k + d] += pos(rng);
    const Quat q = LoadQuat(&m.orientation[4 * k]) * Exp(Vec3(ang(rng), ang(rng), ang(rng)));
    StoreQuat(q, &m.orientation[4 * k]);
  }
  if (scenario != Scenario::kNoise) {
    std::uniform_int_distribution<size_t> pick(0, n - 1);
    for (size_t g = 0; g < n / 100; ++g) {
      const size_t k = pick(rng);
      const Vec3 shift = 0.05 * RandomUnit(rng);
      for (int d = 0; d < 3; ++d) m.position[3 * k + d] += shift[d];
      const Quat q = LoadQuat(&m.orientation[4 * k]) * Exp(20 * kPi / 180 * RandomUnit(rng));
      StoreQuat(q, &m.orientation[4 * k]);
    }
  }
  if (in_gap != nullptr) in_gap->assign(n, 0);
  if (scenario == Scenario::kGaps) {
    m.weight.assign(n, 1.0);
    const double t0 = m.time.front(), span = m.time.back() - t0;
    for (double at : {0.25, 0.5, 0.75}) {
      const double begin = t0 + at * span;
      for (size_t k = 0; k < n; ++k) {
        if (m.time[k] >= begin && m.time[k] < begin + 0.5) {
          m.weight[k] = 0;
          if (in_gap != nullptr) (*in_gap)[k] = 1;
        }
      }
    }
  }
  return m;
}

Errors Compare(const Motion& truth, const Motion& estimate, const std::vector<uint8_t>& mask,
               uint8_t select) {
  double p = 0, a = 0;
  size_t count = 0;
  for (size_t k = 0; k < truth.frames(); ++k) {
    if (!mask.empty() && mask[k] != select) continue;
    ++count;
    for (int d = 0; d < 3; ++d) {
      const double e = estimate.position[3 * k + d] - truth.position[3 * k + d];
      p += e * e;
    }
    const double angle = Log(LoadQuat(&truth.orientation[4 * k]).conjugate() *
                             LoadQuat(&estimate.orientation[4 * k]))
                             .norm();
    a += angle * angle;
  }
  Errors e;
  if (count == 0) return e;
  e.position_mm = 1000 * std::sqrt(p / count);
  e.angle_deg = 180 / kPi * std::sqrt(a / count);
  return e;
}

absl::StatusOr<Reference> ResampleReference(const Motion& capture, const Motion& estimate) {
  const size_t n = estimate.frames();
  Reference ref{estimate, std::vector<uint8_t>(n, 0)};
  ref.motion.weight.clear();
  std::vector<size_t> covered;
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    const double t = estimate.time[i];
    while (j + 1 < capture.frames() && capture.time[j + 1] < t) ++j;
    if (j + 1 >= capture.frames() || capture.time[j] > t ||
        capture.time[j + 1] - capture.time[j] > 0.05) {
      continue;
    }
    const double s = (t - capture.time[j]) / (capture.time[j + 1] - capture.time[j]);
    for (int d = 0; d < 3; ++d) {
      ref.motion.position[3 * i + d] =
          (1 - s) * capture.position[3 * j + d] + s * capture.position[3 * (j + 1) + d];
    }
    StoreQuat(
        LoadQuat(&capture.orientation[4 * j]).slerp(s, LoadQuat(&capture.orientation[4 * (j + 1)])),
        &ref.motion.orientation[4 * i]);
    ref.mask[i] = 1;
    covered.push_back(i);
  }
  if (covered.size() < 10) {
    return absl::InvalidArgumentError(
        "the capture covers fewer than 10 of the estimate's instants");
  }
  Eigen::Matrix3Xd from(3, covered.size()), to(3, covered.size());
  for (size_t c = 0; c < covered.size(); ++c) {
    from.col(c) = Eigen::Map<const Vec3>(&ref.motion.position[3 * covered[c]]);
    to.col(c) = Eigen::Map<const Vec3>(&estimate.position[3 * covered[c]]);
  }
  const Eigen::Matrix4d fit = Eigen::umeyama(from, to, /*with_scaling=*/false);
  const Eigen::Matrix3d rotation = fit.topLeftCorner<3, 3>();
  const Quat turn(rotation);
  for (size_t i : covered) {
    const Vec3 p =
        rotation * Eigen::Map<const Vec3>(&ref.motion.position[3 * i]) + fit.topRightCorner<3, 1>();
    std::copy_n(p.data(), 3, &ref.motion.position[3 * i]);
    StoreQuat(turn * LoadQuat(&ref.motion.orientation[4 * i]), &ref.motion.orientation[4 * i]);
  }
  return ref;
}

absl::StatusOr<Motion> Smooth(const Motion& in, const SmoothingOptions& options,
                              TrackSummary* summary) {
  Motion out = in;
  absl::StatusOr<TrackSummary> s =
      SmoothTrack(in.view(), options,
                  TrackOutput{absl::MakeSpan(out.position), absl::MakeSpan(out.orientation)});
  if (!s.ok()) return s.status();
  if (summary != nullptr) *summary = *s;
  return out;
}

Motion Butterworth(const Motion& in, double position_cutoff_hz, double orientation_cutoff_hz) {
  Motion out = in;
  const int64_t n = static_cast<int64_t>(in.frames());
  // Fill weight-0 frames from their observed neighbours, as an animation tool would.
  std::vector<int64_t> observed;
  for (int64_t k = 0; k < n; ++k) {
    if (in.weight.empty() || in.weight[k] > 0) observed.push_back(k);
  }
  for (size_t i = 0; i + 1 < observed.size(); ++i) {
    const int64_t a = observed[i], b = observed[i + 1];
    for (int64_t k = a + 1; k < b; ++k) {
      const double s = (in.time[k] - in.time[a]) / (in.time[b] - in.time[a]);
      for (int d = 0; d < 3; ++d) {
        out.position[3 * k + d] = (1 - s) * in.position[3 * a + d] + s * in.position[3 * b + d];
      }
      StoreQuat(LoadQuat(&in.orientation[4 * a]).slerp(s, LoadQuat(&in.orientation[4 * b])),
                &out.orientation[4 * k]);
    }
  }
  for (int64_t k = 0; k < n && !observed.empty(); ++k) {  // ends: hold
    const int64_t from = k < observed.front()  ? observed.front()
                         : k > observed.back() ? observed.back()
                                               : k;
    if (from == k) continue;
    std::copy_n(&in.position[3 * from], 3, &out.position[3 * k]);
    std::copy_n(&in.orientation[4 * from], 4, &out.orientation[4 * k]);
  }
  // Continuous signs, then each component filtered, then renormalised.
  for (int64_t k = 1; k < n; ++k) {
    double dot = 0;
    for (int d = 0; d < 4; ++d)
      dot += out.orientation[4 * k + d] * out.orientation[4 * (k - 1) + d];
    if (dot < 0) {
      for (int d = 0; d < 4; ++d) out.orientation[4 * k + d] = -out.orientation[4 * k + d];
    }
  }
  const double h = MedianStep(in.time);
  for (int d = 0; d < 3; ++d) FiltFilt(&out.position[d], 3, n, position_cutoff_hz, h);
  for (int d = 0; d < 4; ++d) FiltFilt(&out.orientation[d], 4, n, orientation_cutoff_hz, h);
  for (int64_t k = 0; k < n; ++k) {
    StoreQuat(LoadQuat(&out.orientation[4 * k]).normalized(), &out.orientation[4 * k]);
  }
  out.weight.clear();
  return out;
}

absl::StatusOr<Row> Evaluate(const Motion& truth, Scenario scenario, unsigned seed,
                             int scan_points) {
  std::vector<uint8_t> in_gap;
  const Motion noisy = Corrupt(truth, scenario, seed, &in_gap);
  Row row;
  TrackSummary summary;
  absl::StatusOr<Motion> automatic = Smooth(noisy, SmoothingOptions(), &summary);
  if (!automatic.ok()) return automatic.status();
  row.automatic = Compare(truth, *automatic);
  row.automatic_position_hz = summary.position.cutoff_hz;
  row.automatic_orientation_hz = summary.orientation.cutoff_hz;
  row.outliers = summary.position.outliers + summary.orientation.outliers;
  if (scenario == Scenario::kGaps) {
    row.filled = Compare(truth, *automatic, in_gap, 1);
    row.observed = Compare(truth, *automatic, in_gap, 0);
    Motion gapped = truth;
    gapped.weight = noisy.weight;
    SmoothingOptions interpolate;
    interpolate.alpha = 0;
    interpolate.beta = 0;
    absl::StatusOr<Motion> fill = Smooth(gapped, interpolate);
    if (!fill.ok()) return fill.status();
    row.truth_fill = Compare(truth, *fill, in_gap, 1);
    row.raw_observed = Compare(truth, noisy, in_gap, 0);
  }
  row.oracle.position_mm = row.oracle.angle_deg = 1e300;
  row.butterworth = row.oracle;
  for (double cutoff : ScanCutoffs(MedianStep(truth.time), scan_points)) {
    SmoothingOptions plain;
    plain.position_cutoff_hz = cutoff;
    plain.orientation_cutoff_hz = cutoff;
    absl::StatusOr<Motion> fixed = Smooth(noisy, plain);
    if (!fixed.ok()) return fixed.status();
    // Each curve keeps its own best cutoff.
    auto keep_best = [cutoff](const Errors& e, Errors& best, double& position_hz,
                              double& orientation_hz) {
      if (e.position_mm < best.position_mm) best.position_mm = e.position_mm, position_hz = cutoff;
      if (e.angle_deg < best.angle_deg) best.angle_deg = e.angle_deg, orientation_hz = cutoff;
    };
    keep_best(Compare(truth, *fixed), row.oracle, row.oracle_position_hz,
              row.oracle_orientation_hz);
    keep_best(Compare(truth, Butterworth(noisy, cutoff, cutoff)), row.butterworth,
              row.butterworth_position_hz, row.butterworth_orientation_hz);
  }
  return row;
}

}  // namespace posefair::fidelity
