// posefair::Client: the C++ client library of the MotionSmoother service. Smooths tracks with
// deadlines, and sends captures too large for one message through SmoothChunked by itself.
#ifndef POSEFAIR_CLIENT_CLIENT_H_
#define POSEFAIR_CLIENT_CLIENT_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/channel.h"
#include "posefair/v1/posefair.grpc.pb.h"

namespace posefair {

class Client {
 public:
  explicit Client(std::shared_ptr<grpc::Channel> channel);

  // Smooths `tracks` in one call (Smooth) or, when the request would exceed
  // `max_message_bytes`, in one chunked call (SmoothChunked); either way the response has the
  // tracks in request order with every input frame. gRPC errors come back as absl statuses with
  // the same code and message.
  absl::StatusOr<v1::SmoothResponse> Smooth(const std::vector<v1::Track>& tracks,
                                            const v1::SmoothingOptions& options,
                                            absl::Duration timeout = absl::Minutes(10));

  // The largest message sent in one piece; the service's default limit is 4 MiB.
  void set_max_message_bytes(size_t bytes) { max_message_bytes_ = bytes; }

 private:
  absl::StatusOr<v1::SmoothResponse> SmoothChunked(const std::vector<v1::Track>& tracks,
                                                   const v1::SmoothingOptions& options,
                                                   absl::Duration timeout);

  std::unique_ptr<v1::MotionSmoother::Stub> stub_;
  size_t max_message_bytes_ = 3u << 20;  // margin under 4 MiB for framing
};

// A channel to `target`, any gRPC target URI ("host:port", "dns:///host:port", or a list
// "ipv4:10.0.0.1:50051,10.0.0.2:50051"). Calls are balanced over every address the target
// resolves to (gRPC's round_robin: a headless Kubernetes Service resolves to one address per
// pod), and Smooth and health checks are retried on UNAVAILABLE, which is what a replica that
// is going away answers (draining) or causes (connection lost). SmoothChunked and SmoothStream
// are not retried: the server holds their state, so the client must start them again.
std::shared_ptr<grpc::Channel> CreateServiceChannel(const std::string& target);

// The service config CreateServiceChannel uses (JSON), for clients in other languages.
const char* ServiceConfigJson();

// A gRPC status as the absl status of the same code and message.
absl::Status FromGrpcStatus(const grpc::Status& status);

// Asks the grpc.health.v1 service whether the server is SERVING.
absl::Status CheckHealth(const std::shared_ptr<grpc::Channel>& channel, absl::Duration timeout);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_CLIENT_H_
