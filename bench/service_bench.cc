// posefair_service_bench: what the service adds to the core (serialisation, copies,
// validation, transport) for 1k-100k-frame tracks over loopback, throughput with 32
// concurrent clients sending 1k-frame requests, and what Prometheus metrics add; every
// comparison measured side by side in the same run.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <thread>
#include <vector>

#include "core/numerics/quaternion.h"
#include "core/batch/smoother.h"
#include "grpcpp/grpcpp.h"
#include "server/heap_retention.h"
#include "server/motion_smoother_service.h"
#include "server/service_metrics.h"
#include "server/track_codec.h"

namespace posefair {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

v1::Track MakeTrack(int n) {
  std::mt19937 rng(7);
  std::normal_distribution<double> pos(0, 0.002), ang(0, 0.5 * 3.14159265358979 / 180);
  v1::Track t;
  t.set_name("bench");
  for (int k = 0; k < n; ++k) {
    const double s = k * 0.01;
    t.add_time(s);
    t.add_position(0.3 * std::sin(1.1 * s) + pos(rng));
    t.add_position(0.2 * std::cos(0.7 * s) + pos(rng));
    t.add_position(1.5 + pos(rng));
    const Quat q = Exp(Vec3(0.8 * std::sin(0.9 * s), 0.5 * std::cos(1.3 * s), 0.6 * s)) *
                   Exp(Vec3(ang(rng), ang(rng), ang(rng)));
    t.add_orientation(q.w());
    t.add_orientation(q.x());
    t.add_orientation(q.y());
    t.add_orientation(q.z());
  }
  return t;
}

// A service on its own loopback port, with `metrics` (null: none) counting its calls.
struct BenchServer {
  BenchServer(WorkerPool& pool, const ServiceLimits& limits, CallMetrics* metrics,
              bool log_calls)
      : service(pool, limits) {
    service.set_metrics(metrics);
    service.set_log_calls(log_calls);
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.SetMaxReceiveMessageSize(64 << 20);
    builder.SetMaxSendMessageSize(64 << 20);
    builder.RegisterService(&service);
    server = builder.BuildAndStart();
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    args.SetMaxSendMessageSize(64 << 20);
    stub = v1::MotionSmoother::NewStub(grpc::CreateCustomChannel(
        "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials(), args));
  }
  MotionSmootherService service;
  std::unique_ptr<grpc::Server> server;
  std::unique_ptr<v1::MotionSmoother::Stub> stub;
};

// The same Smooth calls to two services, one counting into Prometheus metrics (scraped as a
// Prometheus would, every 100 ms here) and one without, in alternating pairs.
int CompareMetrics(WorkerPool& pool, const ServiceLimits& limits) {
  ServiceMetrics metrics;
  BenchServer off(pool, limits, nullptr, false), on(pool, limits, &metrics, false);
  std::atomic<bool> stop{false};
  std::thread scraper([&] {
    while (!stop) {
      metrics.Exposition();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  std::printf("\nmetrics on vs off: the same Smooth calls, alternating pairs (named 6 Hz)\n");
  std::printf("%9s %12s %12s %10s %10s\n", "frames", "off ms", "on ms", "best", "median");
  for (int n : {1000, 10000, 100000}) {
    v1::SmoothRequest request;
    *request.add_tracks() = MakeTrack(n);
    request.mutable_options()->set_position_cutoff_hz(6);
    request.mutable_options()->set_orientation_cutoff_hz(6);
    std::vector<double> offs, ons, ratios;
    const int reps = n >= 100000 ? 15 : 41;
    for (int r = 0; r < reps; ++r) {
      double t[2];
      for (int side = 0; side < 2; ++side) {
        // Which side goes first alternates, so neither always gets the warmer caches.
        BenchServer& s = (side == 0) == (r % 2 == 0) ? off : on;
        grpc::ClientContext context;
        v1::SmoothResponse response;
        const double a = Now();
        if (!s.stub->Smooth(&context, request, &response).ok()) return 1;
        t[&s == &off ? 0 : 1] = Now() - a;
      }
      offs.push_back(t[0]);
      ons.push_back(t[1]);
      ratios.push_back(t[1] / t[0] - 1);
    }
    std::sort(offs.begin(), offs.end());
    std::sort(ons.begin(), ons.end());
    std::sort(ratios.begin(), ratios.end());
    std::printf("%9d %12.3f %12.3f %9.1f%% %9.1f%%\n", n, offs[0] * 1e3, ons[0] * 1e3,
                100 * (ons[0] - offs[0]) / offs[0], 100 * ratios[ratios.size() / 2]);
  }
  stop = true;
  scraper.join();
  return 0;
}

}  // namespace
}  // namespace posefair

int main() {
  using namespace posefair;
  // As posefair-server does by default (--retained_heap_mb); BENCH_RETAINED_HEAP_MB=N runs
  // with another value, BENCH_GLIBC_HEAP=1 with glibc's own behaviour.
  const char* retained = std::getenv("BENCH_RETAINED_HEAP_MB");
  if (std::getenv("BENCH_GLIBC_HEAP") == nullptr) {
    RetainFreedHeap(size_t(retained ? std::atoi(retained) : kDefaultRetainedHeapMb) << 20);
  }
  WorkerPool pool(1);
  ServiceLimits limits;
  limits.max_message_bytes = 64 << 20;  // as the transport: 1e5 frames in one Smooth
  BenchServer bench(pool, limits, nullptr, /*log_calls=*/true);
  v1::MotionSmoother::Stub* stub = bench.stub.get();
  std::fprintf(stderr, "(the server logs each call; its lines are on stderr)\n");

  std::printf("service overhead over loopback: Smooth (client to response) vs SmoothTrack alone\n");
  std::printf("%9s %12s %12s %10s %10s\n", "frames", "core ms", "Smooth ms", "best", "median");
  for (int n : {1000, 10000, 100000}) {
    v1::SmoothRequest request;
    *request.add_tracks() = MakeTrack(n);
    // Named cutoffs: the service's own cost against the paper's solve (the default automatic
    // mode makes the core part larger and the ratio smaller).
    request.mutable_options()->set_position_cutoff_hz(6);
    request.mutable_options()->set_orientation_cutoff_hz(6);
    const v1::Track& t = request.tracks(0);
    // Paired runs, so both sides see the same machine state; the best and the median pair.
    std::vector<double> cores, rpcs, ratios;
    const int reps = n >= 100000 ? 15 : 31;
    for (int r = 0; r < reps; ++r) {
      v1::Track out;
      const double a = Now();
      TrackOutput o = PrepareOutput(t, out);
      const absl::StatusOr<SmoothingOptions> options = FromProto(request.options());
      if (!options.ok() || !SmoothTrack(ViewOf(t), *options, o).ok()) return 1;
      cores.push_back(Now() - a);
      grpc::ClientContext context;
      v1::SmoothResponse response;
      const double b = Now();
      if (!stub->Smooth(&context, request, &response).ok()) return 1;
      rpcs.push_back(Now() - b);
      ratios.push_back(rpcs.back() / cores.back() - 1);
    }
    std::sort(cores.begin(), cores.end());
    std::sort(rpcs.begin(), rpcs.end());
    std::sort(ratios.begin(), ratios.end());
    std::printf("%9d %12.3f %12.3f %9.1f%% %9.1f%%\n", n, cores[0] * 1e3, rpcs[0] * 1e3,
                100 * (rpcs[0] - cores[0]) / cores[0], 100 * ratios[ratios.size() / 2]);
  }

  std::printf("\nthroughput: 32 concurrent clients, 1000-frame requests, 5 s\n");
  v1::SmoothRequest small;
  *small.add_tracks() = MakeTrack(1000);
  small.mutable_options()->set_position_cutoff_hz(6);
  small.mutable_options()->set_orientation_cutoff_hz(6);
  std::atomic<bool> stop{false};
  std::vector<std::vector<double>> latencies(32);
  std::vector<std::thread> clients;
  const double start = Now();
  for (int c = 0; c < 32; ++c) {
    clients.emplace_back([&, c] {
      while (!stop) {
        grpc::ClientContext context;
        v1::SmoothResponse response;
        const double a = Now();
        if (!stub->Smooth(&context, small, &response).ok()) continue;
        latencies[c].push_back(Now() - a);
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::seconds(5));
  stop = true;
  for (std::thread& t : clients) t.join();
  const double elapsed = Now() - start;
  std::vector<double> all;
  for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
  std::sort(all.begin(), all.end());
  auto pct = [&](double p) { return all[std::min(all.size() - 1, size_t(p * all.size()))]; };
  std::printf("%zu requests, %.0f requests/s, %.0f frames/s, latency p50 %.2f ms p99 %.2f ms\n",
              all.size(), all.size() / elapsed, 1000 * all.size() / elapsed, pct(0.5) * 1e3,
              pct(0.99) * 1e3);
  return CompareMetrics(pool, limits);
}
