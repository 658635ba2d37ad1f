// posefair::Client: the C++ client library of the MotionSmoother service. Smooths tracks with
// deadlines, and sends captures too large for one message through SmoothChunked by itself.
#ifndef POSEFAIR_CLIENT_CLIENT_H_
#define POSEFAIR_CLIENT_CLIENT_H_

#include <chrono>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/channel.h"
#include "posefair/v1/posefair.grpc.pb.h"
#include "proto/posefair/v1/chunking.h"

namespace posefair {

class Client {
 public:
  // `auth_token`, when not empty, goes with every call as 'authorization: Bearer TOKEN'.
  explicit Client(std::shared_ptr<grpc::Channel> channel, std::string auth_token = "");

  // Smooths `tracks` in one call (Smooth) or, when the request would exceed
  // `max_message_bytes`, in one chunked call (SmoothChunked); either way the response has the
  // tracks in request order with every input frame. gRPC errors come back as absl statuses with
  // the same code and message. A chunked call that fails because the server went away
  // (ServerWentAway) is sent again whole, up to kGoneAttempts times within `timeout`,
  // backing off as the channel's retries of Smooth do.
  absl::StatusOr<v1::SmoothResponse> Smooth(const std::vector<v1::Track>& tracks,
                                            const v1::SmoothingOptions& options,
                                            absl::Duration timeout = absl::Minutes(10));

  // The largest message sent in one piece; the service's default limit is 4 MiB.
  void set_max_message_bytes(size_t bytes) { max_message_bytes_ = bytes; }

 private:
  absl::StatusOr<v1::SmoothResponse> SmoothChunked(const std::vector<v1::Track>& tracks,
                                                   const v1::SmoothingOptions& options,
                                                   absl::Duration timeout);
  absl::StatusOr<v1::SmoothResponse> SmoothChunkedOnce(
      const std::vector<v1::Track>& tracks, const v1::SmoothingOptions& options,
      std::chrono::system_clock::time_point deadline);

  std::unique_ptr<v1::MotionSmoother::Stub> stub_;
  std::string auth_token_;
  size_t max_message_bytes_ = v1::kMaxUnchunkedRequestBytes;
};

// Whether a call failed because its server went away: UNAVAILABLE (draining, or the connection
// lost) or CANCELLED (gRPC 1.51 gives that to calls that reach a server as it shuts down,
// grpc/grpc#41785). Such a call may be made again, elsewhere: Client makes a chunked call up
// to kGoneAttempts times in all, `posefair stream` reopens a stream up to kGoneAttempts times,
// each pausing GoneBackoff(k) after the k-th failure.
bool ServerWentAway(const absl::Status& status);
inline constexpr int kGoneAttempts = 5;
// 0.1 s, 0.2 s, 0.4 s, 0.8 s, then 1 s: the channel's retry policy for Smooth.
absl::Duration GoneBackoff(int attempt);

// A channel to `target`, any gRPC target URI ("host:port", "dns:///host:port", or a list
// "ipv4:10.0.0.1:50051,10.0.0.2:50051"). Calls are balanced over every address the target
// resolves to (gRPC's round_robin: a headless Kubernetes Service resolves to one address per
// pod), and Smooth and health checks are retried on UNAVAILABLE, which is what a replica that
// is going away answers (draining) or causes (connection lost), and on CANCELLED, which gRPC
// gives calls that reach a replica as it shuts down (grpc/grpc#41785). SmoothChunked and
// SmoothStream are not retried by the channel (the server holds their state): Client sends a
// chunked call again itself, and a live stream's owner reconnects.
std::shared_ptr<grpc::Channel> CreateServiceChannel(const std::string& target);

// How to reach a server that has TLS: files as posefair-server's --tls_* flags take them.
struct ConnectionOptions {
  std::string tls_ca;           // PEM CAs to trust; set: the channel uses TLS
  std::string tls_cert;         // PEM client certificate, for mutual TLS (with tls_key)
  std::string tls_key;          // its private key
  std::string tls_server_name;  // the name to expect in the server's certificate, when the
                                // target's host is not that name (an IP address, a test)
};

// The same channel with TLS when options.tls_ca is set; InvalidArgument when a file cannot be
// read or only one of tls_cert/tls_key is given.
absl::StatusOr<std::shared_ptr<grpc::Channel>> CreateServiceChannel(
    const std::string& target, const ConnectionOptions& options);

// The first token of a file of tokens (one per line, '#' comments), as a client sends it.
absl::StatusOr<std::string> ReadAuthToken(const std::string& path);

// Adds 'authorization: Bearer TOKEN' to a call (nothing for an empty token), and a new
// request id as 'x-request-id' (the server logs it and sends it back); returns the id.
std::string Authorize(grpc::ClientContext& context, const std::string& auth_token);

// The service config CreateServiceChannel uses (JSON; proto/posefair/v1/service_config.json,
// which client/python reads too). Retries of Smooth and health checks: up to 5 attempts,
// backing off 0.1 s, 0.2 s, 0.4 s, 0.8 s (jittered by gRPC), on UNAVAILABLE (a draining or
// lost server) and CANCELLED (gRPC 1.51 ends calls that reach a server as it shuts down, before
// any handler saw them, grpc/grpc#41785); both calls are pure functions of their request, so
// running one again is safe. The call's deadline bounds all its attempts together.
const char* ServiceConfigJson();

// A gRPC status as the absl status of the same code and message; with a request id, the
// message ends with " (request id ID)" so an error can be found in the server's log.
absl::Status FromGrpcStatus(const grpc::Status& status, const std::string& request_id = "");

// Asks the grpc.health.v1 service whether the server is SERVING: as a whole (""), or for one
// service by name ("posefair.v1.MotionSmoother").
absl::Status CheckHealth(const std::shared_ptr<grpc::Channel>& channel, absl::Duration timeout,
                         const std::string& service = "");

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_CLIENT_H_
