// posefair-server: the MotionSmoother service with grpc.health.v1 and server reflection,
// configured by flags; SIGTERM/SIGINT stop accepting and drain in-flight calls.
#include <arpa/inet.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/resource_quota.h"
#include "prometheus/exposer.h"
#include "server/heap_retention.h"
#include "server/listener_watchdog.h"
#include "server/motion_smoother_service.h"
#include "server/service_metrics.h"
#include "server/token_authenticator.h"
#include "server/transport_limits.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051", "Address to listen on (host:port).");
ABSL_FLAG(int, worker_threads, 0, "Threads that smooth tracks in parallel (0: one per core).");
ABSL_FLAG(int64_t, max_message_bytes, posefair::ServiceLimits().max_message_bytes,
          "Largest message a call may send or receive, bytes; larger Smooth requests are told to "
          "use SmoothChunked.");
ABSL_FLAG(int64_t, max_frames_per_request, posefair::ServiceLimits().max_frames_per_request,
          "Frames in one Smooth request, over all its tracks.");
ABSL_FLAG(int, max_tracks_per_request, posefair::ServiceLimits().max_tracks_per_request,
          "Tracks in one Smooth request, SmoothChunked call or live stream.");
ABSL_FLAG(int64_t, max_frames_per_track, posefair::ServiceLimits().max_frames_per_track,
          "Frames in one track of a Smooth or SmoothChunked call.");
ABSL_FLAG(int64_t, max_frames_per_chunked_call,
          posefair::ServiceLimits().max_frames_per_chunked_call,
          "Frames in one SmoothChunked call, over all its tracks (the server holds them all).");
ABSL_FLAG(int, max_iterations, posefair::ServiceLimits().max_iterations,
          "Largest max_iterations a call's options may ask for.");
ABSL_FLAG(int, max_streams, posefair::ServiceLimits().max_streams,
          "SmoothStream calls open at once; more get RESOURCE_EXHAUSTED.");
ABSL_FLAG(double, stream_idle_timeout_seconds,
          posefair::ServiceLimits().stream_idle_timeout_seconds,
          "A SmoothStream or SmoothChunked whose client sends nothing for this long ends with "
          "DEADLINE_EXCEEDED, a stream's frames flushed back first (0: no limit).");
ABSL_FLAG(int, max_stream_pending_frames, posefair::ServiceLimits().max_stream_pending_frames,
          "Frames a live track may hold unsent (its fixed-lag window); past it the oldest come "
          "back early. Bounds a stream's memory and its work per frame.");
ABSL_FLAG(int, max_concurrent_rpcs, posefair::ServiceLimits().max_concurrent_calls,
          "Batch calls (Smooth, SmoothChunked) in flight at once; more get RESOURCE_EXHAUSTED.");
ABSL_FLAG(int, max_calls_per_peer, posefair::ServiceLimits().max_calls_per_peer,
          "Batch calls in flight from one peer address; more get RESOURCE_EXHAUSTED. 0: no limit.");
ABSL_FLAG(int, memory_quota_mb, posefair::TransportLimits().memory_quota_mb,
          "Memory gRPC may use for its buffers, MB (its ResourceQuota); 0: no quota.");
ABSL_FLAG(int, max_concurrent_streams_per_connection,
          posefair::TransportLimits().max_concurrent_streams_per_connection,
          "HTTP/2 streams one connection may have open.");
ABSL_FLAG(int, max_header_list_bytes, posefair::TransportLimits().max_header_list_bytes,
          "Largest header list a call may send (bytes).");
ABSL_FLAG(int, min_ping_interval_seconds, posefair::TransportLimits().min_ping_interval_seconds,
          "Client pings closer than this without data are strikes; --max_ping_strikes close "
          "the connection.");
ABSL_FLAG(int, max_ping_strikes, posefair::TransportLimits().max_ping_strikes,
          "Ping strikes before a connection is closed.");
ABSL_FLAG(int, keepalive_seconds, posefair::TransportLimits().keepalive_seconds,
          "The server pings an idle connection this often; no answer within "
          "--keepalive_timeout_seconds drops it.");
ABSL_FLAG(int, keepalive_timeout_seconds, posefair::TransportLimits().keepalive_timeout_seconds,
          "How long a keepalive ping may go unanswered.");
ABSL_FLAG(int, max_connection_idle_seconds, posefair::TransportLimits().max_connection_idle_seconds,
          "A connection with no call for this long is closed (0: never).");
ABSL_FLAG(int, max_connection_age_seconds, posefair::TransportLimits().max_connection_age_seconds,
          "Connections are asked to go away after this long (0: never), with "
          "--max_connection_age_grace_seconds to finish their calls.");
ABSL_FLAG(int, max_connection_age_grace_seconds,
          posefair::TransportLimits().max_connection_age_grace_seconds,
          "How long an aged connection's calls may take to finish.");
ABSL_FLAG(double, listener_check_seconds, 2,
          "How often the server connects to itself to check that its listener still accepts; "
          "three misses in a row drain it and exit 75 for its supervisor to restart it (0: off).");
ABSL_FLAG(int, max_rss_mb, 0,
          "Resident size beyond which the server drains and exits 75 (0: no bound). Set it "
          "below the container's memory limit.");
ABSL_FLAG(double, grace_seconds, 10,
          "On SIGTERM/SIGINT, how long in-flight calls may take to finish before being cancelled.");
ABSL_FLAG(std::string, tls_cert, "",
          "PEM certificate chain of the server; with --tls_key, serve TLS only.");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls_cert.");
ABSL_FLAG(std::string, tls_client_ca, "",
          "PEM CA certificates; when set, clients must present a certificate they signed (mutual "
          "TLS) or are refused.");
ABSL_FLAG(std::string, auth_token_file, "",
          "File of bearer tokens, one per line; calls must send 'authorization: Bearer TOKEN' or "
          "get UNAUTHENTICATED (health checks stay open).");
ABSL_FLAG(bool, insecure, false,
          "Allow listening on a non-loopback address with neither TLS nor a token.");
ABSL_FLAG(std::string, metrics_listen, "",
          "Serve Prometheus metrics on HOST:PORT at /metrics (off when empty). Beyond loopback "
          "only with --insecure or --metrics_allow_remote.");
ABSL_FLAG(bool, metrics_allow_remote, false,
          "Allow --metrics_listen beyond loopback without --insecure: for a port that only the "
          "pod network reaches (the metrics carry no secrets, but tell who reaches them how the "
          "service runs).");
ABSL_FLAG(std::string, log_format, "text",
          "The per-call log line: text, or json (one object per line).");
ABSL_FLAG(int, retained_heap_mb, posefair::kDefaultRetainedHeapMb,
          "Free heap kept mapped per allocator arena for the next calls (0: glibc's default, "
          "which returns it to the kernel and makes each large call fault its memory back in).");

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
// The exit code once stopped: 0 for a signal, kUnhealthyExit when the watchdog stopped it.
constexpr int kUnhealthyExit = 75;  // EX_TEMPFAIL: restart me
std::atomic<int> g_exit_code{0};

absl::StatusOr<std::string> ReadFile(const std::string& path, const char* flag) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in || text.str().empty()) {
    return absl::InvalidArgumentError(absl::StrCat("--", flag, ": cannot read ", path));
  }
  return text.str();
}

// 127.0.0.1:P, localhost:P, [::1]:P: only this machine can connect.
bool IsLoopback(absl::string_view address) {
  const size_t colon = address.rfind(':');
  const absl::string_view host = address.substr(0, colon);
  return host == "localhost" || host == "[::1]" || absl::StartsWith(host, "127.");
}

// Starts the metrics endpoint when --metrics_listen asks for one (null otherwise), after the
// loopback rule; `ok` false (message printed) when the server must not start.
std::unique_ptr<prometheus::Exposer> StartMetrics(posefair::ServiceMetrics& metrics,
                                                  posefair::MotionSmootherService& service,
                                                  bool& ok) {
  ok = true;
  const std::string listen = absl::GetFlag(FLAGS_metrics_listen);
  if (listen.empty()) return nullptr;
  if (!IsLoopback(listen) && !absl::GetFlag(FLAGS_insecure) &&
      !absl::GetFlag(FLAGS_metrics_allow_remote)) {
    std::fprintf(stderr,
                 "posefair-server: refusing metrics on %s beyond loopback; --metrics_allow_remote "
                 "(a port only the pod network reaches) or --insecure allows it\n",
                 listen.c_str());
    ok = false;
    return nullptr;
  }
  posefair::ServiceMetrics::ServiceState state;
  state.calls_in_flight = [&service] { return service.in_flight(); };
  state.max_concurrent_calls = [&service] { return service.limits().max_concurrent_calls; };
  state.open_streams = [&service] { return service.open_streams(); };
  state.max_streams = [&service] { return service.limits().max_streams; };
  state.queued_jobs = [&service] { return service.queued_calls(); };
  state.draining = [&service] { return service.draining(); };
  metrics.SetServiceState(std::move(state));
  absl::StatusOr<std::unique_ptr<prometheus::Exposer>> exposer = metrics.Serve(listen);
  if (!exposer.ok()) {
    std::fprintf(stderr, "posefair-server: %s\n", std::string(exposer.status().message()).c_str());
    ok = false;
    return nullptr;
  }
  // Not "(port N)": that is the gRPC port's line, which scripts and tests read.
  const std::vector<int> ports = (*exposer)->GetListeningPorts();
  std::fprintf(stderr, "posefair-server: metrics at http://%s:%d/metrics\n",
               listen.substr(0, listen.rfind(':')).c_str(), ports.empty() ? 0 : ports[0]);
  service.set_metrics(&metrics);
  return *std::move(exposer);
}

// Insecure credentials, or TLS (mutual with --tls_client_ca) from the flags.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials() {
  const std::string cert = absl::GetFlag(FLAGS_tls_cert), key = absl::GetFlag(FLAGS_tls_key);
  const std::string ca = absl::GetFlag(FLAGS_tls_client_ca);
  if (cert.empty() != key.empty()) {
    return absl::InvalidArgumentError("--tls_cert and --tls_key go together");
  }
  if (cert.empty()) {
    if (!ca.empty())
      return absl::InvalidArgumentError("--tls_client_ca needs --tls_cert and --tls_key");
    return grpc::InsecureServerCredentials();
  }
  grpc::SslServerCredentialsOptions options(
      ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                 : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  absl::StatusOr<std::string> cert_pem = ReadFile(cert, "tls_cert");
  if (!cert_pem.ok()) return cert_pem.status();
  absl::StatusOr<std::string> key_pem = ReadFile(key, "tls_key");
  if (!key_pem.ok()) return key_pem.status();
  options.pem_key_cert_pairs.push_back({*key_pem, *cert_pem});
  if (!ca.empty()) {
    absl::StatusOr<std::string> ca_pem = ReadFile(ca, "tls_client_ca");
    if (!ca_pem.ok()) return ca_pem.status();
    options.pem_root_certs = *ca_pem;
  }
  return grpc::SslServerCredentials(options);
}

// ServiceLimits from the flags (whose defaults are ServiceLimits' own).
posefair::ServiceLimits LimitsFromFlags() {
  posefair::ServiceLimits limits;
  limits.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  limits.max_frames_per_request = absl::GetFlag(FLAGS_max_frames_per_request);
  limits.max_tracks_per_request = absl::GetFlag(FLAGS_max_tracks_per_request);
  limits.max_frames_per_track = absl::GetFlag(FLAGS_max_frames_per_track);
  limits.max_frames_per_chunked_call = absl::GetFlag(FLAGS_max_frames_per_chunked_call);
  limits.max_iterations = absl::GetFlag(FLAGS_max_iterations);
  limits.max_streams = absl::GetFlag(FLAGS_max_streams);
  limits.max_stream_pending_frames = absl::GetFlag(FLAGS_max_stream_pending_frames);
  limits.stream_idle_timeout_seconds = absl::GetFlag(FLAGS_stream_idle_timeout_seconds);
  limits.max_concurrent_calls = absl::GetFlag(FLAGS_max_concurrent_rpcs);
  limits.max_calls_per_peer = absl::GetFlag(FLAGS_max_calls_per_peer);
  return limits;
}

posefair::TransportLimits TransportLimitsFromFlags() {
  posefair::TransportLimits l;
  l.memory_quota_mb = absl::GetFlag(FLAGS_memory_quota_mb);
  l.max_concurrent_streams_per_connection =
      absl::GetFlag(FLAGS_max_concurrent_streams_per_connection);
  l.max_header_list_bytes = absl::GetFlag(FLAGS_max_header_list_bytes);
  l.min_ping_interval_seconds = absl::GetFlag(FLAGS_min_ping_interval_seconds);
  l.max_ping_strikes = absl::GetFlag(FLAGS_max_ping_strikes);
  l.keepalive_seconds = absl::GetFlag(FLAGS_keepalive_seconds);
  l.keepalive_timeout_seconds = absl::GetFlag(FLAGS_keepalive_timeout_seconds);
  l.max_connection_idle_seconds = absl::GetFlag(FLAGS_max_connection_idle_seconds);
  l.max_connection_age_seconds = absl::GetFlag(FLAGS_max_connection_age_seconds);
  l.max_connection_age_grace_seconds = absl::GetFlag(FLAGS_max_connection_age_grace_seconds);
  return l;
}

void ParseFlags(int argc, char** argv) {
  absl::FlagsUsageConfig usage;
  // --help lists this file's flags (absl matches files to the program name otherwise).
  usage.contains_help_flags = [](absl::string_view file) {
    return absl::StrContains(file, "server_main");
  };
  absl::SetFlagsUsageConfig(usage);
  absl::SetProgramUsageMessage("posefair-server --listen=HOST:PORT [flags]");
  absl::ParseCommandLine(argc, argv);
}

// The token file's authenticator, or none without --auth_token_file.
absl::StatusOr<std::optional<posefair::TokenAuthenticator>> Authenticator() {
  const std::string file = absl::GetFlag(FLAGS_auth_token_file);
  if (file.empty()) return std::optional<posefair::TokenAuthenticator>();
  absl::StatusOr<posefair::TokenAuthenticator> a = posefair::TokenAuthenticator::FromFile(file);
  if (!a.ok()) return a.status();
  return std::optional<posefair::TokenAuthenticator>(*std::move(a));
}

// The rule for leaving loopback: TLS or a token, or --insecure said out loud. False (message
// printed) when the server must not start.
bool ListeningIsSafe(const std::string& listen, bool authenticated) {
  const bool tls = !absl::GetFlag(FLAGS_tls_cert).empty();
  if (!tls && !authenticated && !IsLoopback(listen)) {
    if (!absl::GetFlag(FLAGS_insecure)) {
      std::fprintf(stderr,
                   "posefair-server: refusing to listen on %s with neither TLS (--tls_cert, "
                   "--tls_key) nor a token (--auth_token_file); --insecure allows it\n",
                   listen.c_str());
      return false;
    }
    std::fprintf(stderr,
                 "posefair-server: WARNING: listening on %s without TLS or token (--insecure): "
                 "anyone who reaches the port can call\n",
                 listen.c_str());
  }
  std::fprintf(stderr, "posefair-server: TLS %s, token authentication %s\n",
               !tls                                         ? "off"
               : absl::GetFlag(FLAGS_tls_client_ca).empty() ? "on"
                                                            : "on (mutual)",
               authenticated ? "on" : "off");
  return true;
}

// Builds and starts the gRPC server on `listen`; null (message printed) when it cannot listen.
std::unique_ptr<grpc::Server> StartServer(const std::string& listen,
                                          const std::shared_ptr<grpc::ServerCredentials>& creds,
                                          posefair::MotionSmootherService& service, int threads,
                                          int& port) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  port = 0;
  builder.AddListeningPort(listen, creds, &port);
  // The transport takes up to 4x the limit, so that the handler can refuse what is over it
  // with a message that says what to do instead.
  const int64_t max_message = absl::GetFlag(FLAGS_max_message_bytes);
  builder.SetMaxReceiveMessageSize(
      static_cast<int>(std::min<int64_t>(4 * max_message, std::numeric_limits<int>::max())));
  builder.SetMaxSendMessageSize(
      static_cast<int>(std::min<int64_t>(max_message, std::numeric_limits<int>::max())));
  static grpc::ResourceQuota quota("posefair");
  posefair::ApplyTransportLimits(TransportLimitsFromFlags(), quota, builder);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "posefair-server: cannot listen on %s\n", listen.c_str());
    return nullptr;
  }
  // Probes may ask by service name too (Kubernetes, meshes); draining turns both off.
  server->GetHealthCheckService()->SetServingStatus("posefair.v1.MotionSmoother", true);
  std::fprintf(stderr, "posefair-server: listening on %s (port %d), %d worker threads\n",
               listen.c_str(), port, threads);
  return server;
}

// The IPv4 address the listener watchdog connects to: the listen host, loopback for a
// wildcard or a name; empty (no check) for an IPv6 address of its own.
std::string WatchdogHost(const std::string& listen) {
  const std::string host = listen.substr(0, listen.rfind(':'));
  in_addr ignored{};
  if (host == "0.0.0.0" || host == "[::]" || host.empty() || host == "localhost")
    return "127.0.0.1";
  if (inet_pton(AF_INET, host.c_str(), &ignored) == 1) return host;
  return "";
}

// The listener and size checks, when asked for; they stop the server with kUnhealthyExit.
std::unique_ptr<posefair::ListenerWatchdog> StartWatchdog(const std::string& listen, int port) {
  posefair::ListenerWatchdog::Options o;
  o.host = WatchdogHost(listen);
  o.port = port;
  o.period_seconds = absl::GetFlag(FLAGS_listener_check_seconds);
  o.max_resident_bytes = static_cast<size_t>(std::max(0, absl::GetFlag(FLAGS_max_rss_mb))) << 20;
  if (o.host.empty() || o.period_seconds <= 0) return nullptr;
  return std::make_unique<posefair::ListenerWatchdog>(o, [](const std::string& why) {
    std::fprintf(stderr, "posefair-server: unhealthy: %s; draining, then exit %d\n", why.c_str(),
                 kUnhealthyExit);
    g_exit_code = kUnhealthyExit;
    g_stop = true;
  });
}

// Drain: report NOT_SERVING so orchestrators send no more, refuse new calls with UNAVAILABLE
// (clients retry elsewhere), let the calls inside handlers finish and their responses leave,
// and only then shut down: shutting down with calls in flight, even with a deadline, loses the
// last responses.
void Drain(grpc::Server& server, posefair::MotionSmootherService& service) {
  std::fprintf(stderr, "posefair-server: stopping; draining for up to %.1f s\n",
               absl::GetFlag(FLAGS_grace_seconds));
  server.GetHealthCheckService()->SetServingStatus(false);
  service.StartDraining();
  const auto grace_end =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(absl::GetFlag(FLAGS_grace_seconds) * 1000));
  while (service.in_flight() > 0 && std::chrono::steady_clock::now() < grace_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // responses on the wire
  if (g_exit_code == kUnhealthyExit) {
    // An unhealthy server does not wait for gRPC's orderly shutdown: under a flood that takes
    // seconds, and the process keeps growing meanwhile. Its calls are done; its supervisor
    // restarts it.
    std::fprintf(stderr, "posefair-server: exit %d\n", kUnhealthyExit);
    std::fflush(stderr);
    std::_Exit(kUnhealthyExit);
  }
  server.Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
  server.Wait();
}

}  // namespace

int main(int argc, char** argv) {
  ParseFlags(argc, argv);
  const size_t retained_mb =
      static_cast<size_t>(std::max(0, absl::GetFlag(FLAGS_retained_heap_mb)));
  posefair::RetainFreedHeap(retained_mb << 20);

  int threads = absl::GetFlag(FLAGS_worker_threads);
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  posefair::WorkerPool pool(threads - 1);  // the calling handler thread works too
  posefair::MotionSmootherService service(pool, LimitsFromFlags());

  const std::string listen = absl::GetFlag(FLAGS_listen);
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials = Credentials();
  absl::StatusOr<std::optional<posefair::TokenAuthenticator>> authenticator = Authenticator();
  for (const absl::Status& s : {credentials.status(), authenticator.status()}) {
    if (!s.ok()) {
      std::fprintf(stderr, "posefair-server: %s\n", std::string(s.message()).c_str());
      return 2;
    }
  }
  if (*authenticator) service.set_authenticator(&**authenticator);
  if (!ListeningIsSafe(listen, authenticator->has_value())) return 2;
  absl::StatusOr<posefair::LogFormat> log_format =
      posefair::LogFormatFromName(absl::GetFlag(FLAGS_log_format));
  if (!log_format.ok()) {
    std::fprintf(stderr, "posefair-server: %s\n", std::string(log_format.status().message()).c_str());
    return 2;
  }
  service.set_log_format(*log_format);
  posefair::ServiceMetrics metrics;
  bool metrics_ok = true;
  std::unique_ptr<prometheus::Exposer> metrics_endpoint = StartMetrics(metrics, service, metrics_ok);
  if (!metrics_ok) return 2;

  // Before the server starts: a SIGTERM right after startup must drain too, not kill.
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  const rlim_t files = posefair::RaiseFdLimit();
  int port = 0;
  std::unique_ptr<grpc::Server> server = StartServer(listen, *credentials, service, threads, port);
  if (server == nullptr) return 1;
  std::fprintf(stderr, "posefair-server: up to %llu open files\n",
               static_cast<unsigned long long>(files));
  std::unique_ptr<posefair::ListenerWatchdog> watchdog = StartWatchdog(listen, port);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  Drain(*server, service);
  watchdog.reset();
  server.reset();
  metrics_endpoint.reset();
  std::fprintf(stderr, "posefair-server: stopped\n");
  return g_exit_code;
}
