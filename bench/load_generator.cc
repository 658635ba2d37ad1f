// posefair_load: load and soak against a posefair-server process on loopback. N clients in a
// closed loop (or, with --rate, an open loop at a fixed request rate), mixing Smooth,
// SmoothChunked and SmoothStream on gRPC's callback API; reports requests/s, frames/s,
// p50/p99/p999 latency per method, errors by status code and the server's RSS over time.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "client/client.h"
#include "client/live_stream.h"
#include "core/numerics/quaternion.h"
#include "grpcpp/grpcpp.h"
#include "tests/support/server_process.h"

ABSL_FLAG(std::string, server, "", "posefair-server binary to start on a loopback port");
ABSL_FLAG(std::string, server_flag, "--max_streams=1024", "One more flag for the server");
ABSL_FLAG(int, clients, 16, "Concurrent clients");
ABSL_FLAG(double, seconds, 10, "How long to run");
ABSL_FLAG(double, rate, 0, "Requests/s in all (open loop); 0: closed loop, as fast as answered");
ABSL_FLAG(double, report_every, 0, "Seconds between interim reports (0: only the total)");
ABSL_FLAG(int, smooth_frames, 1000, "Frames per Smooth request");
ABSL_FLAG(int, chunked_frames, 60000, "Frames per SmoothChunked request");
ABSL_FLAG(bool, automatic, false,
          "Batch calls in the default mode (GCV strength, Huber loss); else named 6 Hz cutoffs, "
          "the paper's least squares, as the README's load figures");
ABSL_FLAG(int, stream_frames, 500, "Frames per SmoothStream call (10 per message)");

namespace posefair {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

v1::Track MakeTrack(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.002);
  v1::Track t;
  t.set_name("load");
  for (int k = 0; k < n; ++k) {
    const double s = k * 0.01;
    t.add_time(s);
    for (double v : {0.3 * std::sin(1.1 * s), 0.2 * std::cos(0.7 * s), 1.5}) t.add_position(v + noise(rng));
    const Quat q = Exp(Vec3(0.8 * std::sin(0.9 * s) + noise(rng), 0.5 * std::cos(1.3 * s), 0.6 * s));
    for (double v : {q.w(), q.x(), q.y(), q.z()}) t.add_orientation(v);
  }
  return t;
}

// The server's resident set, from /proc.
double RssMb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024;
  }
  return 0;
}

struct Stats {
  std::mutex mu;
  std::map<std::string, std::vector<double>> latency;  // per method, seconds
  std::map<std::string, int64_t> errors;                // "method CODE"
  int64_t frames = 0;
  void Add(const std::string& method, double seconds, const grpc::Status& s, int64_t n) {
    std::lock_guard<std::mutex> lock(mu);
    if (s.ok()) {
      latency[method].push_back(seconds);
      frames += n;
    } else {
      ++errors[method + " " + std::to_string(s.error_code()) + " " + s.error_message()];
    }
  }
  void Clear() {
    std::lock_guard<std::mutex> lock(mu);
    latency.clear();
    errors.clear();
    frames = 0;
  }
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

// The batch calls' options: see --automatic.
v1::SmoothingOptions RequestOptions() {
  v1::SmoothingOptions o;
  if (!absl::GetFlag(FLAGS_automatic)) {
    o.set_position_cutoff_hz(6);
    o.set_orientation_cutoff_hz(6);
  }
  return o;
}

// One call of each kind, waiting for its completion (the call itself runs on the callback API).
grpc::Status CallSmooth(v1::MotionSmoother::Stub& stub, const v1::SmoothRequest& request) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  v1::SmoothResponse response;
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status status;
  stub.async()->Smooth(&context, &request, &response, [&](grpc::Status s) {
    std::lock_guard<std::mutex> lock(mu);
    status = s;
    done = true;
    cv.notify_one();
  });
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done; });
  if (status.ok() && response.tracks(0).time_size() != request.tracks(0).time_size()) {
    return grpc::Status(grpc::StatusCode::DATA_LOSS, "frames lost");
  }
  return status;
}

grpc::Status CallChunked(const std::shared_ptr<grpc::Channel>& channel, const v1::Track& track) {
  absl::StatusOr<v1::SmoothResponse> r =
      Client(channel).Smooth({track}, RequestOptions(), absl::Seconds(120));
  if (!r.ok()) return grpc::Status(static_cast<grpc::StatusCode>(r.status().code()),
                                   std::string(r.status().message()));
  if (r->tracks(0).time_size() != track.time_size()) {
    return grpc::Status(grpc::StatusCode::DATA_LOSS, "frames lost");
  }
  return grpc::Status::OK;
}

grpc::Status CallStream(v1::MotionSmoother::Stub& stub, const v1::Track& track) {
  std::atomic<int64_t> back{0};
  v1::StreamConfig config;
  config.set_lag_seconds(0.05);
  absl::StatusOr<std::unique_ptr<LiveStream>> s = LiveStream::Open(
      stub, config, [&](const v1::StreamResponse& r) {
        for (const v1::Track& t : r.frames()) back += t.time_size();
      });
  if (!s.ok()) return grpc::Status(grpc::StatusCode::INTERNAL, "open failed");
  for (int k = 0; k < track.time_size(); k += 10) {
    v1::StreamRequest request;
    v1::Track* part = request.add_frames();
    part->set_name("load");
    const int end = std::min(track.time_size(), k + 10);
    part->mutable_time()->Add(track.time().begin() + k, track.time().begin() + end);
    part->mutable_position()->Add(track.position().begin() + 3 * k, track.position().begin() + 3 * end);
    part->mutable_orientation()->Add(track.orientation().begin() + 4 * k,
                                     track.orientation().begin() + 4 * end);
    if (!(*s)->Send(request)) break;
  }
  const absl::Status st = (*s)->Finish();
  if (!st.ok()) return grpc::Status(static_cast<grpc::StatusCode>(st.code()), std::string(st.message()));
  if (back != track.time_size()) return grpc::Status(grpc::StatusCode::DATA_LOSS, "frames lost");
  return grpc::Status::OK;
}

void Report(const char* label, Stats& stats, double elapsed, double rss) {
  std::lock_guard<std::mutex> lock(stats.mu);
  int64_t requests = 0;
  for (const auto& [m, v] : stats.latency) requests += v.size();
  int64_t errors = 0;
  for (const auto& [e, n] : stats.errors) errors += n;
  std::printf("%-10s %8.1f s %9.1f req/s %11.0f frames/s %6lld errors  server RSS %6.1f MB "
              "(median of the interval's samples)\n",
              label, elapsed, requests / elapsed, stats.frames / elapsed,
              static_cast<long long>(errors), rss);
  for (const auto& [m, v] : stats.latency) {
    std::printf("  %-14s %7zu calls  p50 %8.2f ms  p99 %8.2f ms  p999 %8.2f ms\n", m.c_str(),
                v.size(), Percentile(v, 0.5) * 1e3, Percentile(v, 0.99) * 1e3,
                Percentile(v, 0.999) * 1e3);
  }
  for (const auto& [e, n] : stats.errors) {
    std::printf("  error %-40s x %lld\n", e.c_str(), static_cast<long long>(n));
  }
  std::fflush(stdout);
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  using namespace posefair;
  absl::ParseCommandLine(argc, argv);
  const std::string binary = absl::GetFlag(FLAGS_server);
  if (binary.empty()) {
    std::fprintf(stderr, "posefair_load: --server=PATH/posefair-server is required\n");
    return 2;
  }
  testing::ServerProcess server(binary.c_str(), {absl::GetFlag(FLAGS_server_flag)});
  if (server.port() == 0) return 1;
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  v1::SmoothRequest smooth;
  *smooth.add_tracks() = MakeTrack(absl::GetFlag(FLAGS_smooth_frames), 1);
  *smooth.mutable_options() = RequestOptions();
  const v1::Track chunked = MakeTrack(absl::GetFlag(FLAGS_chunked_frames), 2);
  const v1::Track live = MakeTrack(absl::GetFlag(FLAGS_stream_frames), 3);
  const int clients = absl::GetFlag(FLAGS_clients);
  const double seconds = absl::GetFlag(FLAGS_seconds), rate = absl::GetFlag(FLAGS_rate);
  const double every = absl::GetFlag(FLAGS_report_every);
  std::printf("posefair_load: %d clients, %.0f s, %s; mix 80%% Smooth (%d frames), 15%% "
              "SmoothStream (%d frames), 5%% SmoothChunked (%d frames)\n",
              clients, seconds, rate > 0 ? ("open loop at " + std::to_string(rate) + " req/s").c_str()
                                         : "closed loop",
              absl::GetFlag(FLAGS_smooth_frames), absl::GetFlag(FLAGS_stream_frames),
              absl::GetFlag(FLAGS_chunked_frames));
  Stats total, interval;
  std::atomic<bool> stop{false};
  const auto start = Clock::now();
  std::atomic<int64_t> issued{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      auto stub = v1::MotionSmoother::NewStub(channel);
      std::mt19937 rng(100 + c);
      std::uniform_real_distribution<double> pick(0, 1);
      while (!stop) {
        if (rate > 0) {  // open loop: request k is due at start + k / rate
          const int64_t k = issued++;
          const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(k / rate));
          if (due > start + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(seconds))) {
            break;
          }
          std::this_thread::sleep_until(due);
        }
        const double p = pick(rng);
        const auto a = Clock::now();
        grpc::Status s;
        std::string method;
        int64_t frames = 0;
        if (p < 0.80) {
          method = "Smooth";
          s = CallSmooth(*stub, smooth);
          frames = smooth.tracks(0).time_size();
        } else if (p < 0.95) {
          method = "SmoothStream";
          s = CallStream(*stub, live);
          frames = live.time_size();
        } else {
          method = "SmoothChunked";
          s = CallChunked(channel, chunked);
          frames = chunked.time_size();
        }
        const double d = Seconds(Clock::now() - a);
        total.Add(method, d, s, frames);
        interval.Add(method, d, s, frames);
      }
    });
  }
  auto last = start;
  double peak_rss = RssMb(server.pid());
  // RSS moves by ~100 MB with the SmoothChunked calls in flight at the instant it is read, so
  // each interval reports the median of its 5 samples per second: growth, not the instant's mix.
  std::vector<double> samples, all_samples;
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  while (Seconds(Clock::now() - start) < seconds) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const double rss = RssMb(server.pid());
    peak_rss = std::max(peak_rss, rss);
    samples.push_back(rss);
    all_samples.push_back(rss);
    if (every > 0 && Seconds(Clock::now() - last) >= every) {
      char label[32];
      std::snprintf(label, sizeof label, "t=%.0fs", Seconds(Clock::now() - start));
      Report(label, interval, Seconds(Clock::now() - last), median(samples));
      interval.Clear();
      samples.clear();
      last = Clock::now();
    }
  }
  stop = true;
  for (std::thread& t : threads) t.join();
  Report("total", total, Seconds(Clock::now() - start), median(all_samples));
  std::printf("server RSS peak %.1f MB\n", peak_rss);
  server.Signal(SIGTERM);
  server.Wait();
  std::lock_guard<std::mutex> lock(total.mu);
  return total.errors.empty() ? 0 : 1;
}
