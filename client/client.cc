// Client: Smooth for requests that fit one message, SmoothChunked runs otherwise.
#include "client/client.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "proto/posefair/v1/chunking.h"
#include "client/service_config_json.h"

namespace posefair {
namespace {

// Frames per request chunk: 64 bytes of payload per frame (time, x y z, w x y z, weight).

void SetDeadline(grpc::ClientContext& context, absl::Duration timeout) {
  context.set_deadline(std::chrono::system_clock::now() + absl::ToChronoMilliseconds(timeout));
}

template <typename T>
void AppendRange(const google::protobuf::RepeatedField<T>& from, int begin, int end,
                 google::protobuf::RepeatedField<T>* to) {
  if (from.empty()) return;
  to->Add(from.begin() + begin, from.begin() + end);
}

absl::StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in || text.str().empty())
    return absl::InvalidArgumentError(absl::StrCat("cannot read ", path));
  return text.str();
}

}  // namespace

bool ServerWentAway(const absl::Status& status) {
  return status.code() == absl::StatusCode::kUnavailable ||
         status.code() == absl::StatusCode::kCancelled;
}

absl::Duration GoneBackoff(int attempt) {
  return std::min(absl::Milliseconds(100) * (int64_t{1} << std::min(attempt - 1, 4)),
                  absl::Seconds(1));
}

const char* ServiceConfigJson() { return kServiceConfigJson; }

std::shared_ptr<grpc::Channel> CreateServiceChannel(const std::string& target) {
  return *CreateServiceChannel(target, ConnectionOptions());
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> CreateServiceChannel(
    const std::string& target, const ConnectionOptions& options) {
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(ServiceConfigJson());
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (options.tls_cert.empty() != options.tls_key.empty()) {
    return absl::InvalidArgumentError(
        "a client certificate needs its key (and the key its certificate)");
  }
  if (!options.tls_ca.empty()) {
    grpc::SslCredentialsOptions ssl;
    absl::StatusOr<std::string> ca = ReadText(options.tls_ca);
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *ca;
    if (!options.tls_cert.empty()) {
      absl::StatusOr<std::string> cert = ReadText(options.tls_cert);
      if (!cert.ok()) return cert.status();
      absl::StatusOr<std::string> key = ReadText(options.tls_key);
      if (!key.ok()) return key.status();
      ssl.pem_cert_chain = *cert;
      ssl.pem_private_key = *key;
    }
    credentials = grpc::SslCredentials(ssl);
    if (!options.tls_server_name.empty()) {
      args.SetSslTargetNameOverride(options.tls_server_name);
    }
  } else if (!options.tls_cert.empty()) {
    return absl::InvalidArgumentError("a client certificate needs TLS: give the CA to trust too");
  }
  return grpc::CreateCustomChannel(target, credentials, args);
}

absl::StatusOr<std::string> ReadAuthToken(const std::string& path) {
  absl::StatusOr<std::string> text = ReadText(path);
  if (!text.ok()) return text.status();
  for (absl::string_view line : absl::StrSplit(*text, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (!line.empty() && line[0] != '#') return std::string(line);
  }
  return absl::InvalidArgumentError(absl::StrCat(path, ": no token"));
}

std::string Authorize(grpc::ClientContext& context, const std::string& auth_token) {
  if (!auth_token.empty()) context.AddMetadata("authorization", "Bearer " + auth_token);
  thread_local std::mt19937_64 rng(std::random_device{}());
  const std::string id = absl::StrFormat("%016x", rng());
  context.AddMetadata("x-request-id", id);
  return id;
}

absl::Status FromGrpcStatus(const grpc::Status& s, const std::string& request_id) {
  if (s.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()),
                      request_id.empty()
                          ? s.error_message()
                          : absl::StrCat(s.error_message(), " (request id ", request_id, ")"));
}

Client::Client(std::shared_ptr<grpc::Channel> channel, std::string auth_token)
    : stub_(v1::MotionSmoother::NewStub(std::move(channel))), auth_token_(std::move(auth_token)) {}

absl::StatusOr<v1::SmoothResponse> Client::Smooth(const std::vector<v1::Track>& tracks,
                                                  const v1::SmoothingOptions& options,
                                                  absl::Duration timeout) {
  v1::SmoothRequest request;
  *request.mutable_options() = options;
  for (const v1::Track& t : tracks) *request.add_tracks() = t;
  if (request.ByteSizeLong() > max_message_bytes_) {
    return SmoothChunked(tracks, options, timeout);
  }
  grpc::ClientContext context;
  SetDeadline(context, timeout);
  const std::string request_id = Authorize(context, auth_token_);
  v1::SmoothResponse response;
  const grpc::Status status = stub_->Smooth(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status, request_id);
  return response;
}

absl::StatusOr<v1::SmoothResponse> Client::SmoothChunked(const std::vector<v1::Track>& tracks,
                                                         const v1::SmoothingOptions& options,
                                                         absl::Duration timeout) {
  // As the channel's retry policy for Smooth (ServiceConfigJson): a server that went away
  // (UNAVAILABLE: draining or lost; CANCELLED: shut down before a handler saw the call) kept
  // nothing of the upload, and the call is a pure function of it, so it is sent again whole.
  const auto deadline = std::chrono::system_clock::now() + absl::ToChronoMilliseconds(timeout);
  for (int attempt = 1;; ++attempt) {
    absl::StatusOr<v1::SmoothResponse> r = SmoothChunkedOnce(tracks, options, deadline);
    const absl::Duration backoff = GoneBackoff(attempt);
    if (r.ok() || !ServerWentAway(r.status()) || attempt == kGoneAttempts ||
        std::chrono::system_clock::now() + absl::ToChronoMilliseconds(backoff) >= deadline) {
      return r;
    }
    absl::SleepFor(backoff);
  }
}

absl::StatusOr<v1::SmoothResponse> Client::SmoothChunkedOnce(
    const std::vector<v1::Track>& tracks, const v1::SmoothingOptions& options,
    std::chrono::system_clock::time_point deadline) {
  grpc::ClientContext context;
  context.set_deadline(deadline);
  const std::string request_id = Authorize(context, auth_token_);
  auto stream = stub_->SmoothChunked(&context);
  bool first = true;
  for (const v1::Track& t : tracks) {
    const int n = t.time_size();
    int begin = 0;
    do {
      const int end = std::min(n, begin + v1::kFramesPerChunk);
      v1::SmoothChunk chunk;
      if (first) *chunk.mutable_options() = options;
      first = false;
      v1::Track* part = chunk.mutable_track();
      part->set_name(t.name());
      AppendRange(t.time(), begin, end, part->mutable_time());
      AppendRange(t.position(), 3 * begin, 3 * end, part->mutable_position());
      AppendRange(t.orientation(), 4 * begin, 4 * end, part->mutable_orientation());
      AppendRange(t.weight(), begin, end, part->mutable_weight());
      if (begin == 0 && t.has_options()) *part->mutable_options() = t.options();
      // Every pin goes with some chunk, in order, so the server judges the list as given.
      for (int64_t k : t.pinned_frames()) {
        const bool last = end == n;
        if ((k >= begin && k < end) || (last && (k < 0 || k >= n))) {
          part->add_pinned_frames(k - begin);
        }
      }
      if (!stream->Write(chunk)) break;  // the server ended the call; Finish says why
      begin = end;
    } while (begin < n);
  }
  stream->WritesDone();
  v1::SmoothResponse response;
  std::map<std::string, int> index;
  v1::SmoothChunk reply;
  while (stream->Read(&reply)) {
    const v1::Track& part = reply.track();
    auto [it, added] = index.emplace(part.name(), response.tracks_size());
    v1::Track* t = added ? response.add_tracks() : response.mutable_tracks(it->second);
    if (added) t->set_name(part.name());
    t->mutable_time()->MergeFrom(part.time());
    t->mutable_position()->MergeFrom(part.position());
    t->mutable_orientation()->MergeFrom(part.orientation());
    if (reply.has_diagnostics()) *response.add_diagnostics() = reply.diagnostics();
  }
  const grpc::Status status = stream->Finish();
  if (!status.ok()) return FromGrpcStatus(status, request_id);
  if (response.tracks_size() != static_cast<int>(tracks.size())) {
    return absl::InternalError(absl::StrCat("the server returned ", response.tracks_size(),
                                            " tracks for ", tracks.size()));
  }
  return response;
}

absl::Status CheckHealth(const std::shared_ptr<grpc::Channel>& channel, absl::Duration timeout,
                         const std::string& service) {
  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext context;
  SetDeadline(context, timeout);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = health->Check(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  if (response.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return absl::UnavailableError("the server is not SERVING");
  }
  return absl::OkStatus();
}

}  // namespace posefair
