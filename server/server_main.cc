// posefair-server: the MotionSmoother service with grpc.health.v1 and server reflection,
// configured by flags; SIGTERM/SIGINT stop accepting and drain in-flight calls.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/resource_quota.h"
#include "server/heap_retention.h"
#include "server/motion_smoother_service.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051", "Address to listen on (host:port).");
ABSL_FLAG(int, worker_threads, 0,
          "Threads that smooth tracks in parallel (0: one per core).");
ABSL_FLAG(int, max_message_bytes, 4 << 20,
          "Largest request or response message; larger ones get RESOURCE_EXHAUSTED.");
ABSL_FLAG(int64_t, max_frames_per_request, 10'000'000,
          "Frames in one Smooth request, over all its tracks.");
ABSL_FLAG(int, max_tracks_per_request, 1000, "Tracks in one Smooth request.");
ABSL_FLAG(int, max_concurrent_rpcs, 64,
          "Calls served at once (gRPC's thread limit); more wait or get RESOURCE_EXHAUSTED.");
ABSL_FLAG(double, grace_seconds, 10,
          "On SIGTERM/SIGINT, how long in-flight calls may take to finish before being cancelled.");
ABSL_FLAG(int, retained_heap_mb, 256,
          "Free heap kept mapped per allocator arena for the next calls (0: glibc's default, "
          "which returns it to the kernel and makes each large call fault its memory back in).");

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

}  // namespace

int main(int argc, char** argv) {
  absl::FlagsUsageConfig usage;
  // --help lists this file's flags (absl matches files to the program name otherwise).
  usage.contains_help_flags = [](absl::string_view file) {
    return absl::StrContains(file, "server_main");
  };
  absl::SetFlagsUsageConfig(usage);
  absl::SetProgramUsageMessage("posefair-server --listen=HOST:PORT [flags]");
  absl::ParseCommandLine(argc, argv);
  const size_t retained_mb = static_cast<size_t>(std::max(0, absl::GetFlag(FLAGS_retained_heap_mb)));
  posefair::RetainFreedHeap(retained_mb << 20);

  int threads = absl::GetFlag(FLAGS_worker_threads);
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  posefair::WorkerPool pool(threads - 1);  // the calling handler thread works too
  posefair::ServiceLimits limits;
  limits.max_frames_per_request = absl::GetFlag(FLAGS_max_frames_per_request);
  limits.max_tracks_per_request = absl::GetFlag(FLAGS_max_tracks_per_request);
  posefair::MotionSmootherService service(pool, limits);

  // Before the server starts: a SIGTERM right after startup must drain too, not kill.
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(absl::GetFlag(FLAGS_listen), grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(absl::GetFlag(FLAGS_max_message_bytes));
  builder.SetMaxSendMessageSize(absl::GetFlag(FLAGS_max_message_bytes));
  grpc::ResourceQuota quota("posefair");
  quota.SetMaxThreads(absl::GetFlag(FLAGS_max_concurrent_rpcs) + 2);
  builder.SetResourceQuota(quota);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "posefair-server: cannot listen on %s\n",
                 absl::GetFlag(FLAGS_listen).c_str());
    return 1;
  }
  std::fprintf(stderr, "posefair-server: listening on %s (port %d), %d worker threads\n",
               absl::GetFlag(FLAGS_listen).c_str(), port, threads);

  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::fprintf(stderr, "posefair-server: stopping; draining for up to %.1f s\n",
               absl::GetFlag(FLAGS_grace_seconds));
  // Drain: report NOT_SERVING so orchestrators send no more, refuse new calls with
  // UNAVAILABLE (clients retry elsewhere), let the calls inside handlers finish and their
  // responses leave, and only then shut down. (Shutting down with calls in
  // flight, even with a deadline, lost the last responses: their clients saw a reset.)
  server->GetHealthCheckService()->SetServingStatus(false);
  service.StartDraining();
  const auto grace_end = std::chrono::steady_clock::now() +
                         std::chrono::milliseconds(static_cast<int64_t>(
                             absl::GetFlag(FLAGS_grace_seconds) * 1000));
  while (service.in_flight() > 0 && std::chrono::steady_clock::now() < grace_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // responses on the wire
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
  server->Wait();
  server.reset();
  std::fprintf(stderr, "posefair-server: stopped\n");
  return 0;
}
