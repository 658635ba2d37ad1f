// posefair_cli_bench: the whole `posefair smooth` of long TUM files against the core's own
// solve of the same frames, measured side by side in one run: wall time and peak RSS, in-process
// and through --server (a posefair-server process on loopback).
//
// Files: 1 kHz, 1e5 / 1e6 / 3e6 frames, 2 mm and ~0.5 degree of noise, printed as a TUM writer
// prints them (6 decimals); both curves at 6 Hz cutoffs. Targets (the big-files issue): the whole
// run at most 1.3x the solve at 1e6 frames, at most 400 bytes per frame of peak memory beyond
// the file's own size.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "bench/child_process.h"
#include "client/trajectory_file.h"
#include "core/batch/smoother.h"
#include "tests/support/server_process.h"

namespace posefair {
namespace {

void AppendFixed(std::string& out, double v) {
  char buf[48];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, 6);
  out.append(buf, r.ptr);
}

// A seeded 1 kHz headset-like motion with tracker noise, as TUM text.
std::string TumText(int64_t frames) {
  std::mt19937_64 rng(static_cast<uint64_t>(frames));
  std::normal_distribution<double> noise(0.0, 1.0);
  std::string text;
  text.reserve(static_cast<size_t>(frames) * 84);
  text += "# timestamp tx ty tz qx qy qz qw\n";
  for (int64_t i = 0; i < frames; ++i) {
    const double t = 1305031098.0 + i * 1e-3;
    const double s = i * 1e-3;
    const double p[3] = {std::sin(0.5 * s) + 0.002 * noise(rng),
                         std::cos(0.3 * s) + 0.002 * noise(rng),
                         0.1 * std::sin(s) + 0.002 * noise(rng)};
    const double a = 0.5 * std::sin(0.2 * s);
    double q[4] = {0.004 * noise(rng), std::sin(a / 2) + 0.004 * noise(rng), 0.004 * noise(rng),
                   std::cos(a / 2)};
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    AppendFixed(text, t);
    for (double v : p) text += ' ', AppendFixed(text, v);
    for (double v : q) text += ' ', AppendFixed(text, v / norm);
    text += '\n';
  }
  return text;
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The core alone on the file's frames (parsed beforehand): SmoothTrack at 6 Hz.
double SolveSeconds(const TrajectoryFile& f) {
  std::vector<double> p(f.position.size()), q(f.orientation.size());
  SmoothingOptions options;
  options.position_cutoff_hz = 6;
  options.orientation_cutoff_hz = 6;
  const TrackView view{f.time, f.position, f.orientation, {}, {}};
  const auto start = std::chrono::steady_clock::now();
  if (!SmoothTrack(view, options, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)}).ok()) {
    std::fprintf(stderr, "SmoothTrack failed\n");
    std::exit(1);
  }
  return Seconds(start);
}

struct Row {
  int64_t frames;
  double file_bytes, solve;
  ChildRun local, remote;
};

void Print(const std::vector<Row>& rows) {
  std::printf("posefair smooth end to end vs the core's SmoothTrack, TUM at 1 kHz, 6 Hz cutoffs, "
              "best of runs side by side\n");
  std::printf("%9s %8s %8s | %9s %6s %9s %10s | %9s %6s %9s %10s\n", "frames", "file MB",
              "solve s", "in-proc s", "ratio", "peak MB", "B/frame+", "server s", "ratio",
              "peak MB", "B/frame+");
  for (const Row& r : rows) {
    auto beyond = [&](const ChildRun& c) { return (c.peak_rss_bytes - r.file_bytes) / r.frames; };
    std::printf("%9lld %8.1f %8.3f | %9.3f %5.2fx %9.1f %10.0f | %9.3f %5.2fx %9.1f %10.0f\n",
                static_cast<long long>(r.frames), r.file_bytes / 1e6, r.solve,
                r.local.wall_seconds, r.local.wall_seconds / r.solve, r.local.peak_rss_bytes / 1e6,
                beyond(r.local), r.remote.wall_seconds, r.remote.wall_seconds / r.solve,
                r.remote.peak_rss_bytes / 1e6, beyond(r.remote));
  }
  for (const Row& r : rows) {
    if (r.frames != 1'000'000) continue;
    const double ratio = r.local.wall_seconds / r.solve;
    const double bytes = (r.local.peak_rss_bytes - r.file_bytes) / r.frames;
    std::printf("at 1e6 frames, in-process: x%.2f the solve (target <= 1.3): %s; %.0f B/frame "
                "beyond the file (target <= 400): %s\n",
                ratio, ratio <= 1.3 ? "met" : "NOT met", bytes, bytes <= 400 ? "met" : "NOT met");
  }
  std::printf("(\"B/frame+\": the CLI's peak RSS less the file's size, per frame; --server: the "
              "CLI's own, the server runs apart)\n");
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  using namespace posefair;
  std::vector<int64_t> sizes = {100'000, 1'000'000, 3'000'000};
  if (argc > 1) sizes = {std::atoll(argv[1])};
  testing::ServerProcess server(POSEFAIR_SERVER, {"--max_frames_per_track=10000000"});
  if (server.port() == 0) return 1;
  const std::string target = "127.0.0.1:" + std::to_string(server.port());
  std::vector<Row> rows;
  for (const int64_t frames : sizes) {
    const std::string in = "/tmp/posefair_cli_bench_" + std::to_string(getpid()) + ".txt";
    const std::string out = in + ".out.txt";
    const std::string text = TumText(frames);
    std::ofstream(in, std::ios::binary) << text;
    const absl::StatusOr<TrajectoryFile> parsed = ParseTrajectory(text);
    if (!parsed.ok()) return 1;
    Row row{frames, static_cast<double>(text.size()), INFINITY, {INFINITY, 0, 0}, {INFINITY, 0, 0}};
    const std::vector<std::string> smooth = {POSEFAIR_CLI, "smooth", in, "-o", out,
                                             "--position-cutoff", "6", "--orientation-cutoff", "6"};
    std::vector<std::string> remote = smooth;
    remote.insert(remote.end(), {"--server", target});
    // The solve is the denominator: twice per round, so its best is not one noisy sample.
    for (int rep = 0; rep < (frames > 1'000'000 ? 2 : 3); ++rep) {
      row.solve = std::min({row.solve, SolveSeconds(*parsed), SolveSeconds(*parsed)});
      const ChildRun local = RunChild(smooth);
      if (local.wall_seconds < row.local.wall_seconds) row.local = local;
      const ChildRun far = RunChild(remote);
      if (far.wall_seconds < row.remote.wall_seconds) row.remote = far;
    }
    rows.push_back(row);
    std::remove(in.c_str());
    std::remove(out.c_str());
  }
  Print(rows);
  return 0;
}
