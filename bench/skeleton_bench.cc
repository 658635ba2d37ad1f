// Skeletons: world-space joint position error of posefair's default mode, its best single
// cutoff and a zero-lag Butterworth per channel (what Blender's and MotionBuilder's filters do)
// on the CMU take as BVH and as Blender's GLB, with seeded noise, glitches and a root that
// turns (its Euler angles wrap); then the whole `posefair smooth` of a 10-minute, 31-joint,
// 120 Hz BVH against the solver's own time on both cores.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <thread>

#include "bench/child_process.h"
#include "bench/fidelity.h"
#include "client/bvh_file.h"
#include "client/bvh_skeleton.h"
#include "client/gltf_file.h"
#include "core/batch/smoother.h"

namespace posefair {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;
constexpr unsigned kSeeds = 3;

std::string DataPath(const char* name, const char* bundled) {
  const std::string shared = std::string(POSEFAIR_SOURCE_DIR) + "/../shared/data/" + name;
  if (std::ifstream(shared).good()) return shared;
  return bundled ? std::string(POSEFAIR_SOURCE_DIR) + "/data/" + bundled : "";
}

// World positions of every joint at every frame time of the first track, and their RMS
// difference (all joints, all frames).
double WorldRmse(const Rig& rig, const std::vector<JointTrack>& truth,
                 const std::vector<JointTrack>& estimate) {
  double sum = 0;
  size_t count = 0;
  for (double t : truth[0].time) {
    const std::vector<double> a = WorldPositions(rig, truth, t), b = WorldPositions(rig, estimate, t);
    for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
    count += a.size() / 3;
  }
  return std::sqrt(sum / count);
}

std::vector<JointTrack> SmoothAll(const std::vector<JointTrack>& in, const SmoothingOptions& o) {
  std::vector<JointTrack> out = in;
  for (size_t i = 0; i < in.size(); ++i) {
    const JointTrack& src = in[i];
    const TrackView view{src.time, src.position, src.orientation, {}, {}};
    if (!SmoothTrack(view, o, TrackOutput{absl::MakeSpan(out[i].position), absl::MakeSpan(out[i].orientation)})
             .ok()) {
      std::fprintf(stderr, "smoothing %s failed\n", src.name.c_str());
      std::exit(1);
    }
  }
  return out;
}

SmoothingOptions Named(double cutoff_hz) {
  SmoothingOptions o;
  o.position_cutoff_hz = cutoff_hz;
  o.orientation_cutoff_hz = cutoff_hz;
  return o;
}

// One case: the truth, its corrupted copy and how a Butterworth filters the copy.
struct Case {
  const char* name;
  Rig rig;
  std::vector<JointTrack> truth, noisy;
  std::function<std::vector<JointTrack>(double cutoff_hz)> butterworth;
  double h = 0;
};

struct Result {
  double automatic = 0, best = 0, best_hz = 0, butterworth = 0, butterworth_hz = 0;
};

Result Evaluate(const Case& c) {
  Result r;
  r.automatic = WorldRmse(c.rig, c.truth, SmoothAll(c.noisy, SmoothingOptions()));
  r.best = r.butterworth = INFINITY;
  for (double hz : fidelity::ScanCutoffs(c.h, 24)) {
    if (hz < 0.5) continue;
    const double e = WorldRmse(c.rig, c.truth, SmoothAll(c.noisy, Named(hz)));
    if (e < r.best) r.best = e, r.best_hz = hz;
    const double b = WorldRmse(c.rig, c.truth, c.butterworth(hz));
    if (b < r.butterworth) r.butterworth = b, r.butterworth_hz = hz;
  }
  return r;
}

// --- BVH cases: noise on the Euler channels as a file carries them ---------------------

enum class Corruption { kNoise, kGlitches };

// 1 degree per Euler channel and 0.05 units on the root's position per frame; with glitches
// also 1% of frames thrown by 20 degrees on every rotation channel and 2 units on the root.
std::vector<double> CorruptBvh(const BvhFile& f, Corruption c, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> v = f.values;
  for (int64_t k = 0; k < f.frames; ++k) {
    const bool glitch = c == Corruption::kGlitches && u(rng) < 0.01;
    for (const BvhJoint& j : f.joints) {
      for (int d = 0; d < 3; ++d) {
        if (j.has_rotation()) v[k * f.channels + j.rotation_channel[d]] += n(rng) + (glitch ? 20 : 0);
        if (j.has_position()) v[k * f.channels + j.position_channel[d]] += 0.05 * n(rng) + (glitch ? 2 : 0);
      }
    }
  }
  return v;
}

// The root turned about the vertical by `turns` over the take, written back as a file does:
// each frame's angles the principal ones, so they wrap through +-180 degrees.
BvhFile TurnRoot(const BvhFile& f, double turns) {
  BvhFile out = f;
  SkeletonAnimation a = BvhAnimation(f);
  const BvhJoint& root = f.joints[0];
  const JointTrack& t = a.tracks[0];
  for (int64_t k = 0; k < f.frames; ++k) {
    const double* o = &t.orientation[4 * k];
    const double yaw = 2 * 3.14159265358979323846 * turns * k / f.frames;
    const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                 Eigen::Quaterniond(o[0], o[1], o[2], o[3]);
    const EulerAngles e = EulerNearest(q, root.rotation_order, {0, 0, 0});
    for (int i = 0; i < 3; ++i) out.values[k * f.channels + root.rotation_channel[i]] = e[i] / kDeg;
  }
  return out;
}

Case BvhCase(const char* name, const BvhFile& clean, Corruption c, unsigned seed) {
  Case out;
  out.name = name;
  const SkeletonAnimation truth = BvhAnimation(clean);
  out.rig = truth.rig;
  out.truth = truth.tracks;
  BvhFile noisy = clean;
  noisy.values = CorruptBvh(clean, c, seed);
  out.noisy = BvhAnimation(noisy).tracks;
  out.h = clean.frame_time;
  out.butterworth = [noisy](double hz) {
    BvhFile f = noisy;
    for (int ch = 0; ch < f.channels; ++ch) {
      fidelity::FiltFilt(&f.values[ch], f.channels, f.frames, hz, f.frame_time);
    }
    return BvhAnimation(f).tracks;
  };
  return out;
}

// --- GLB cases: Blender's export, quaternion keys ------------------------------------------

Case GlbCase(const char* name, const GltfFile& file, Corruption c, unsigned seed) {
  Case out;
  out.name = name;
  out.rig = file.animation().rig;
  out.truth = file.animation().tracks;
  out.noisy = out.truth;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const size_t keys = out.truth[0].time.size();
  std::vector<uint8_t> glitch(keys);
  for (auto& g : glitch) g = c == Corruption::kGlitches && u(rng) < 0.01;
  for (JointTrack& t : out.noisy) {
    const bool root = out.rig.joints[t.joint].name == "Hips";
    for (size_t k = 0; k < t.time.size(); ++k) {
      double* o = &t.orientation[4 * k];
      const Eigen::Vector3d v = kDeg * Eigen::Vector3d(n(rng), n(rng), n(rng)) +
                                Eigen::Vector3d::Constant(glitch[k] ? 20 * kDeg : 0.0);
      const Eigen::Quaterniond q = Eigen::Quaterniond(o[0], o[1], o[2], o[3]) *
                                   Eigen::Quaterniond(Eigen::AngleAxisd(v.norm(), v.normalized()));
      o[0] = q.w(), o[1] = q.x(), o[2] = q.y(), o[3] = q.z();
      if (!root || t.position.empty()) continue;
      for (int d = 0; d < 3; ++d) t.position[3 * k + d] += 0.003 * n(rng) + (glitch[k] ? 0.1 : 0);
    }
  }
  out.h = out.truth[0].time[1] - out.truth[0].time[0];
  const std::vector<JointTrack> noisy = out.noisy;
  const double h = out.h;
  out.butterworth = [noisy, h](double hz) {
    std::vector<JointTrack> f = noisy;
    for (JointTrack& t : f) {
      const int64_t m = static_cast<int64_t>(t.time.size());
      for (int d = 0; d < 3 && !t.position.empty(); ++d) fidelity::FiltFilt(&t.position[d], 3, m, hz, h);
      for (int d = 0; d < 4; ++d) fidelity::FiltFilt(&t.orientation[d], 4, m, hz, h);
      for (int64_t k = 0; k < m; ++k) {  // what Blender does after filtering quaternion curves
        Eigen::Map<Eigen::Vector4d>(&t.orientation[4 * k]).normalize();
      }
    }
    return f;
  };
  return out;
}

Result Mean(const std::vector<Result>& rs) {
  Result m;
  for (const Result& r : rs) {
    m.automatic += r.automatic / rs.size(), m.best += r.best / rs.size();
    m.butterworth += r.butterworth / rs.size();
    m.best_hz += r.best_hz / rs.size(), m.butterworth_hz += r.butterworth_hz / rs.size();
  }
  return m;
}

void PrintRow(const char* name, const Result& r, const char* verdict) {
  std::printf("%-34s %9.4f %9.4f (%5.2f Hz) %9.4f (%5.2f Hz)  x%.3f  x%.3f  %s\n", name,
              r.automatic, r.best, r.best_hz, r.butterworth, r.butterworth_hz, r.automatic / r.best,
              r.automatic / r.butterworth, verdict);
}

template <typename Make>
Result Run(Make make) {
  std::vector<Result> rs;
  for (unsigned seed = 1; seed <= kSeeds; ++seed) rs.push_back(Evaluate(make(seed)));
  return Mean(rs);
}

void FidelityTable() {
  absl::StatusOr<BvhFile> bvh = ReadBvhFile(DataPath("cmu_131_01_walk.bvh", "cmu_131_01_walk_2s.bvh"));
  if (!bvh.ok()) {
    std::fprintf(stderr, "%s\n", std::string(bvh.status().message()).c_str());
    std::exit(1);
  }
  std::printf("world-space joint position RMSE (file units; BVH: CMU units, GLB: metres), mean "
              "of %u seeds\n", kSeeds);
  std::printf("%-34s %9s %9s %10s %9s %10s  %6s  %6s\n", "case", "default", "best cut", "",
              "Butterw.", "", "a/b", "a/c");
  const Result noise = Run([&](unsigned s) { return BvhCase("", *bvh, Corruption::kNoise, s); });
  PrintRow("BVH, 1 deg + root noise", noise,
           noise.automatic <= 1.05 * noise.best ? "(a) within 5% of (b): met" : "(a) within 5% of (b): NOT met");
  const Result glitches = Run([&](unsigned s) { return BvhCase("", *bvh, Corruption::kGlitches, s); });
  PrintRow("BVH, + 1% glitch frames", glitches,
           glitches.automatic <= 0.70 * glitches.butterworth ? "(a) <= 0.70 (c): met" : "(a) <= 0.70 (c): NOT met");
  const BvhFile turned = TurnRoot(*bvh, 2);
  const Result wrap = Run([&](unsigned s) { return BvhCase("", turned, Corruption::kNoise, s); });
  const bool unaffected = std::abs(wrap.automatic / noise.automatic - 1) < 0.10;
  const bool breaks = wrap.butterworth > 2 * noise.butterworth;
  char verdict[160];
  std::snprintf(verdict, sizeof verdict, "(a) x%.3f of unwrapped, (c) x%.2f: %s",
                wrap.automatic / noise.automatic, wrap.butterworth / noise.butterworth,
                unaffected && breaks ? "met" : "NOT met");
  PrintRow("BVH, noise, root turns (wraps)", wrap, verdict);
  const std::string glb = DataPath("cmu_131_01_walk_blender.glb", nullptr);
  if (glb.empty()) {
    std::printf("(GLB rows need ../shared/data/cmu_131_01_walk_blender.glb)\n");
    return;
  }
  absl::StatusOr<GltfFile> g = GltfFile::Read(glb);
  if (!g.ok()) {
    std::fprintf(stderr, "%s\n", std::string(g.status().message()).c_str());
    std::exit(1);
  }
  const Result gn = Run([&](unsigned s) { return GlbCase("", *g, Corruption::kNoise, s); });
  PrintRow("GLB, 1 deg + root noise", gn,
           gn.automatic <= 1.05 * gn.best ? "(a) within 5% of (b): met" : "(a) within 5% of (b): NOT met");
  const Result gg = Run([&](unsigned s) { return GlbCase("", *g, Corruption::kGlitches, s); });
  PrintRow("GLB, + 1% glitch frames", gg,
           gg.automatic <= 0.70 * gg.butterworth ? "(a) <= 0.70 (c): met" : "(a) <= 0.70 (c): NOT met");
}

// --- speed ------------------------------------------------------------------------------

// The take mirrored back and forth to `frames` frames (continuous), with 1 degree of noise.
std::string LongTake(const BvhFile& f, int64_t frames) {
  std::string text = f.text.substr(0, f.motion_begin);
  const size_t at = text.find("Frames:");
  text.replace(at, text.find('\n', at) - at, "Frames: " + std::to_string(frames));
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 1);
  char buf[32];
  for (int64_t k = 0; k < frames; ++k) {
    const int64_t period = 2 * (f.frames - 1);
    int64_t src = k % period;
    if (src >= f.frames) src = period - src;
    for (int c = 0; c < f.channels; ++c) {
      std::snprintf(buf, sizeof buf, c ? " %.4f" : "%.4f", f.values[src * f.channels + c] + n(rng));
      text += buf;
    }
    text += "\n";
  }
  return text;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The solver alone on both cores: every track's SmoothTrack, tracks shared by two threads.
double SolveSeconds(const SkeletonAnimation& a) {
  std::vector<JointTrack> out = a.tracks;
  const double start = Now();
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next++) < a.tracks.size();) {
      const JointTrack& t = a.tracks[i];
      const TrackView view{t.time, t.position, t.orientation, {}, {}};
      (void)SmoothTrack(view, Named(6),
                        TrackOutput{absl::MakeSpan(out[i].position), absl::MakeSpan(out[i].orientation)});
    }
  };
  std::thread other(work);
  work();
  other.join();
  return Now() - start;
}

// The CLI end to end: wall seconds and CPU seconds of the child.
std::pair<double, double> CliSeconds(const std::string& in, const std::string& out) {
  const ChildRun run = RunChild({POSEFAIR_CLI, "smooth", in, "-o", out, "--position-cutoff", "6",
                                 "--orientation-cutoff", "6"});
  return {run.wall_seconds, run.cpu_seconds};
}

void SpeedTable() {
  absl::StatusOr<BvhFile> take = ReadBvhFile(DataPath("cmu_131_01_walk.bvh", "cmu_131_01_walk_2s.bvh"));
  if (!take.ok()) std::exit(1);
  const int64_t frames = 72000;
  const std::string in = "/tmp/posefair_skeleton_bench_" + std::to_string(getpid()) + ".bvh";
  const std::string out = in + ".out.bvh";
  std::ofstream(in, std::ios::binary) << LongTake(*take, frames);
  absl::StatusOr<BvhFile> big = ReadBvhFile(in);
  if (!big.ok()) std::exit(1);
  const SkeletonAnimation a = BvhAnimation(*big);
  double solve = INFINITY, wall = INFINITY, cpu = 0;
  for (int rep = 0; rep < 3; ++rep) {  // side by side, best of three each
    solve = std::min(solve, SolveSeconds(a));
    const auto [w, c] = CliSeconds(in, out);
    if (w < wall) wall = w, cpu = c;
  }
  std::remove(in.c_str());
  std::remove(out.c_str());
  std::printf("\n31-joint BVH, %lld frames at 120 Hz (10 min), 6 Hz cutoffs, %u cores here\n",
              static_cast<long long>(frames), std::thread::hardware_concurrency());
  std::printf("  solver alone on 2 threads   %.3f s\n", solve);
  std::printf("  posefair smooth end to end  %.3f s wall, %.3f s CPU (%.2f cores busy)\n", wall, cpu,
              cpu / wall);
  std::printf("  ratio x%.3f (target <= 1.3): %s\n", wall / solve, wall <= 1.3 * solve ? "met" : "NOT met");
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  const bool speed_only = argc > 1 && std::string(argv[1]) == "--speed";
  if (!speed_only) posefair::FidelityTable();
  posefair::SpeedTable();
  return 0;
}
