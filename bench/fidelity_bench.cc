// Prints the fidelity table of the auto-strength issue for every trajectory in ../shared/data
// (or the bundled one): RMSE of posefair's default mode, the oracle cutoff and the best
// Butterworth, under noise, glitches and gaps, and whether each target holds.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "bench/fidelity.h"
#include "server/worker_pool.h"

namespace {

using posefair::fidelity::Motion;
using posefair::fidelity::Row;
using posefair::fidelity::Scenario;

// `--seeds=N` (optional, first): also the targets' ratios over seeds 1..N, as ranges.
int SeedsFlag(int argc, char** argv) {
  return argc > 1 && std::strncmp(argv[1], "--seeds=", 8) == 0 ? std::atoi(argv[1] + 8) : 0;
}

std::vector<std::string> DataFiles(int argc, char** argv) {
  std::vector<std::string> files;
  for (int i = SeedsFlag(argc, argv) > 0 ? 2 : 1; i < argc; ++i) files.push_back(argv[i]);
  if (!files.empty()) return files;
  for (const char* dir : {POSEFAIR_SOURCE_DIR "/../shared/data", POSEFAIR_SOURCE_DIR "/data"}) {
    if (!std::filesystem::is_directory(dir)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() == ".txt") files.push_back(entry.path().string());
    }
    if (!files.empty()) break;
  }
  std::sort(files.begin(), files.end());
  return files;
}

// A SLAM estimate `A-x.txt` beside the motion capture `A-groundtruth.txt` of the same run: the
// smoothers once more, scored against the capture instead of the estimate's own file. The
// oracle above learns the estimate's own errors as motion; this shows which cutoff is closer
// to what the camera did.
int PrintAgainstCapture(const std::string& path) {
  const std::filesystem::path p(path);
  const std::string stem = p.stem().string();
  const size_t dash = stem.rfind('-');
  if (dash == std::string::npos || stem.substr(dash + 1) == "groundtruth") return 0;
  const std::filesystem::path capture_path =
      p.parent_path() / (stem.substr(0, dash) + "-groundtruth.txt");
  if (!std::filesystem::exists(capture_path)) return 0;
  absl::StatusOr<Motion> estimate = posefair::fidelity::LoadMotion(path);
  absl::StatusOr<Motion> capture = posefair::fidelity::LoadMotion(capture_path.string());
  if (!estimate.ok() || !capture.ok()) return 1;
  absl::StatusOr<posefair::fidelity::Reference> ref =
      posefair::fidelity::ResampleReference(*capture, *estimate);
  if (!ref.ok()) {
    std::fprintf(stderr, "%s: %s\n", path.c_str(), std::string(ref.status().message()).c_str());
    return 1;
  }
  std::printf("\n%s scored against %s (same run, rigidly aligned), mm / deg\n",
              p.filename().string().c_str(), capture_path.filename().string().c_str());
  const posefair::fidelity::Errors file_error =
      posefair::fidelity::Compare(ref->motion, *estimate, ref->mask);
  std::printf("  the file itself: %.3f / %.3f\n", file_error.position_mm, file_error.angle_deg);
  for (Scenario s : {Scenario::kNoise, Scenario::kGlitches}) {
    absl::StatusOr<Row> r = posefair::fidelity::Evaluate(*estimate, s, 7, 40);
    if (!r.ok()) return 1;
    const Motion noisy = posefair::fidelity::Corrupt(*estimate, s, 7);
    auto score = [&](const posefair::SmoothingOptions& o) {
      absl::StatusOr<Motion> m = posefair::fidelity::Smooth(noisy, o);
      return m.ok() ? posefair::fidelity::Compare(ref->motion, *m, ref->mask)
                    : posefair::fidelity::Errors{-1, -1};
    };
    posefair::SmoothingOptions file_oracle;
    file_oracle.position_cutoff_hz = r->oracle_position_hz;
    file_oracle.orientation_cutoff_hz = r->oracle_orientation_hz;
    const posefair::fidelity::Errors automatic = score(posefair::SmoothingOptions());
    const posefair::fidelity::Errors at_file_oracle = score(file_oracle);
    const posefair::fidelity::Errors butterworth = posefair::fidelity::Compare(
        ref->motion,
        posefair::fidelity::Butterworth(noisy, r->butterworth_position_hz,
                                        r->butterworth_orientation_hz),
        ref->mask);
    // The oracle of the capture: the best of the same scan, scored against the capture.
    posefair::fidelity::Errors best{1e300, 1e300};
    double best_hz[2] = {0, 0};
    for (double c :
         posefair::fidelity::ScanCutoffs(posefair::fidelity::MedianStep(noisy.time), 40)) {
      posefair::SmoothingOptions o;
      o.position_cutoff_hz = o.orientation_cutoff_hz = c;
      const posefair::fidelity::Errors e = score(o);
      if (e.position_mm < best.position_mm) best.position_mm = e.position_mm, best_hz[0] = c;
      if (e.angle_deg < best.angle_deg) best.angle_deg = e.angle_deg, best_hz[1] = c;
    }
    std::printf(
        "  %-20s default %.3f / %.3f (%.2f / %.2f Hz); the file's oracle cutoff %.3f / "
        "%.3f (%.2f / %.2f Hz); its Butterworth %.3f / %.3f; the capture's oracle %.3f / "
        "%.3f (%.2f / %.2f Hz)\n",
        posefair::fidelity::ScenarioName(s), automatic.position_mm, automatic.angle_deg,
        r->automatic_position_hz, r->automatic_orientation_hz, at_file_oracle.position_mm,
        at_file_oracle.angle_deg, r->oracle_position_hz, r->oracle_orientation_hz,
        butterworth.position_mm, butterworth.angle_deg, best.position_mm, best.angle_deg,
        best_hz[0], best_hz[1]);
  }
  return 0;
}

// The target ratios of one file over seeds 1..seeds: min - max of each.
int PrintSeedRanges(const std::string& path, int seeds) {
  absl::StatusOr<Motion> truth = posefair::fidelity::LoadMotion(path);
  if (!truth.ok()) return 1;
  struct Range {
    double lo = 1e300, hi = 0;
    void Add(double v) { lo = std::min(lo, v), hi = std::max(hi, v); }
  };
  Range noise[2], glitches[2], fill[2], fill_vs_input[2];
  for (int seed = 1; seed <= seeds; ++seed) {
    absl::StatusOr<Row> n = posefair::fidelity::Evaluate(*truth, Scenario::kNoise, seed, 40);
    absl::StatusOr<Row> g = posefair::fidelity::Evaluate(*truth, Scenario::kGlitches, seed, 40);
    absl::StatusOr<Row> p = posefair::fidelity::Evaluate(*truth, Scenario::kGaps, seed, 40);
    if (!n.ok() || !g.ok() || !p.ok()) return 1;
    noise[0].Add(n->automatic.position_mm / n->oracle.position_mm);
    noise[1].Add(n->automatic.angle_deg / n->oracle.angle_deg);
    glitches[0].Add(g->automatic.position_mm / g->butterworth.position_mm);
    glitches[1].Add(g->automatic.angle_deg / g->butterworth.angle_deg);
    fill[0].Add(p->filled.position_mm / p->observed.position_mm);
    fill[1].Add(p->filled.angle_deg / p->observed.angle_deg);
    fill_vs_input[0].Add(p->filled.position_mm / p->raw_observed.position_mm);
    fill_vs_input[1].Add(p->filled.angle_deg / p->raw_observed.angle_deg);
  }
  auto show = [](const Range* r) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "x%.3f-%.3f / x%.3f-%.3f", r[0].lo, r[0].hi, r[1].lo, r[1].hi);
    return std::string(buf);
  };
  std::printf(
      "%-32s seeds 1-%d: noise vs oracle %s; glitches vs Butterworth %s; filled vs "
      "observed %s; filled vs the input's error %s\n",
      std::filesystem::path(path).filename().string().c_str(), seeds, show(noise).c_str(),
      show(glitches).c_str(), show(fill).c_str(), show(fill_vs_input).c_str());
  return 0;
}

// One row of the table and its target; false when the target is not met.
bool PrintRow(const std::string& name, Scenario s, const Row& row) {
  const Row* r = &row;  // the table's columns, as the loop printed them
  std::string target;
  bool met = true;
  char buf[256];
  if (s == Scenario::kNoise) {
    const double p = r->automatic.position_mm / r->oracle.position_mm;
    const double a = r->automatic.angle_deg / r->oracle.angle_deg;
    met = p <= 1.10 && a <= 1.10;
    std::snprintf(buf, sizeof buf, "vs oracle x%.3f / x%.3f (<= 1.10)", p, a);
  } else if (s == Scenario::kGlitches) {
    const double p = r->automatic.position_mm / r->butterworth.position_mm;
    const double a = r->automatic.angle_deg / r->butterworth.angle_deg;
    met = p <= 0.70 && a <= 0.70;
    std::snprintf(buf, sizeof buf, "vs Butterworth x%.3f / x%.3f (<= 0.70)", p, a);
  } else {
    const double p = r->filled.position_mm / r->observed.position_mm;
    const double a = r->filled.angle_deg / r->observed.angle_deg;
    met = p <= 2 && a <= 2;
    std::snprintf(buf, sizeof buf,
                  "filled/observed x%.2f / x%.2f (<= 2); filled %.2f mm / %.2f deg, the "
                  "truth's own fill %.2f / %.2f, the input at the observed frames %.2f / "
                  "%.2f",
                  p, a, r->filled.position_mm, r->filled.angle_deg, r->truth_fill.position_mm,
                  r->truth_fill.angle_deg, r->raw_observed.position_mm, r->raw_observed.angle_deg);
  }
  target = std::string(buf) + (met ? "  met" : "  NOT MET");
  std::printf("%-32s %-20s | %7.3f / %7.3f | %7.3f / %7.3f | %7.3f / %7.3f | %s\n", name.c_str(),
              posefair::fidelity::ScenarioName(s), r->automatic.position_mm, r->automatic.angle_deg,
              r->oracle.position_mm, r->oracle.angle_deg, r->butterworth.position_mm,
              r->butterworth.angle_deg, target.c_str());
  std::printf(
      "%-32s %-20s   cutoffs Hz: default %.2f / %.2f, oracle %.2f / %.2f, "
      "Butterworth %.2f / %.2f; outliers flagged %lld\n",
      "", "", r->automatic_position_hz, r->automatic_orientation_hz, r->oracle_position_hz,
      r->oracle_orientation_hz, r->butterworth_position_hz, r->butterworth_orientation_hz,
      static_cast<long long>(r->outliers));
  return met;
}

// The kinds of trajectory the shared files lack: a 1 Hz vehicle track (a GPS receiver's
// rate: every step longer than the 1 s gap floor), a 10 Hz KITTI sequence read through the
// KITTI reader and a turntable (a steady turn, where the default mode goes stiffest); seeded
// noise and glitches as above.
int PrintOtherKinds() {
  absl::StatusOr<Motion> kitti =
      posefair::fidelity::ThroughKittiFile(posefair::fidelity::VehicleTrack(10, 4541, 3), 10);
  if (!kitti.ok()) {
    std::fprintf(stderr, "KITTI: %s\n", std::string(kitti.status().message()).c_str());
    return -1;
  }
  const std::pair<std::string, Motion> kinds[] = {
      {"vehicle track, 1 Hz (1800 s)", posefair::fidelity::VehicleTrack(1, 1800, 2)},
      {"KITTI sequence, 10 Hz (4541)", *kitti},
      {"turntable, 1 rad/s, 100 Hz (30 s)", posefair::fidelity::Turntable(100, 3000, 1)}};
  int failures = 0;
  for (const auto& [name, truth] : kinds) {
    for (Scenario s : {Scenario::kNoise, Scenario::kGlitches}) {
      absl::StatusOr<Row> r = posefair::fidelity::Evaluate(truth, s, 7, 40);
      if (!r.ok()) {
        std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(r.status().message()).c_str());
        return -1;
      }
      failures += !PrintRow(name, s, *r);
    }
  }
  return failures;
}

}  // namespace

int main(int argc, char** argv) {
  int failures = 0;
  std::printf("%-32s %-20s | %17s | %17s | %17s | %s\n", "file", "scenario", "default mm / deg",
              "oracle mm / deg", "Butterw. mm / deg", "target");
  for (const std::string& path : DataFiles(argc, argv)) {
    absl::StatusOr<posefair::fidelity::Motion> truth = posefair::fidelity::LoadMotion(path);
    if (!truth.ok()) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(), std::string(truth.status().message()).c_str());
      return 1;
    }
    const std::string name = std::filesystem::path(path).filename().string();
    for (Scenario s : {Scenario::kNoise, Scenario::kGlitches, Scenario::kGaps}) {
      absl::StatusOr<Row> r = posefair::fidelity::Evaluate(*truth, s, 7, 40);
      if (!r.ok()) {
        std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(r.status().message()).c_str());
        return 1;
      }
      failures += !PrintRow(name, s, *r);
      std::fflush(stdout);
    }
  }
  const int other = PrintOtherKinds();
  if (other < 0) return 1;
  failures += other;
  std::printf("%d target(s) not met\n", failures);
  for (const std::string& path : DataFiles(argc, argv)) {
    if (PrintAgainstCapture(path) != 0) return 1;
  }
  if (const int seeds = SeedsFlag(argc, argv); seeds > 0) {
    std::printf("\nthe same ratios over other noise seeds (min - max)\n");
    for (const std::string& path : DataFiles(argc, argv)) {
      if (PrintSeedRanges(path, seeds) != 0) return 1;
    }
  }

  // What the default mode costs over one named-cutoff solve, same run (best of 5 each), on one
  // thread and on the service's pool with one worker beside the caller (run_jobs: pieces, curves
  // and GCV grids at once).
  std::printf(
      "\ncost of the default mode (GCV + Huber rounds) against one solve at named 6 Hz "
      "cutoffs, best of 5; \"2 threads\": on a pool of one worker and the caller\n");
  for (const std::string& path : DataFiles(argc, argv)) {
    absl::StatusOr<posefair::fidelity::Motion> m = posefair::fidelity::LoadMotion(path);
    if (!m.ok()) return 1;
    const posefair::fidelity::Motion noisy =
        posefair::fidelity::Corrupt(*m, Scenario::kGlitches, 7);
    posefair::SmoothingOptions modes[3];
    modes[1].position_cutoff_hz = 6;
    modes[1].orientation_cutoff_hz = 6;
    posefair::WorkerPool pool(1);
    modes[2].run_jobs = [&pool](std::vector<std::function<void()>> jobs) {
      pool.RunAll(std::move(jobs));
    };
    double best[3] = {1e300, 1e300, 1e300};
    for (int rep = 0; rep < 5; ++rep) {
      for (int mode = 0; mode < 3; ++mode) {
        const auto t0 = std::chrono::steady_clock::now();
        if (!posefair::fidelity::Smooth(noisy, modes[mode]).ok()) return 1;
        best[mode] =
            std::min(best[mode],
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
    }
    std::printf("%-32s %7zu frames: default %8.2f ms, named %7.2f ms, x%.1f (%.0f ns/frame); "
                "2 threads %8.2f ms, x%.1f\n",
                std::filesystem::path(path).filename().string().c_str(), m->frames(), best[0] * 1e3,
                best[1] * 1e3, best[0] / best[1], best[0] / m->frames() * 1e9, best[2] * 1e3,
                best[2] / best[1]);
  }
  return 0;
}
