// Handlers of MotionSmoother; one log line per call on stderr.
#include "server/motion_smoother_service.h"

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/smoother.h"
#include "server/track_codec.h"

namespace posefair {
namespace {

grpc::StatusCode ToGrpc(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kInvalidArgument: return grpc::StatusCode::INVALID_ARGUMENT;
    case absl::StatusCode::kCancelled: return grpc::StatusCode::CANCELLED;
    case absl::StatusCode::kDeadlineExceeded: return grpc::StatusCode::DEADLINE_EXCEEDED;
    case absl::StatusCode::kResourceExhausted: return grpc::StatusCode::RESOURCE_EXHAUSTED;
    case absl::StatusCode::kFailedPrecondition: return grpc::StatusCode::FAILED_PRECONDITION;
    default: return grpc::StatusCode::INTERNAL;
  }
}

const char* CodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK: return "OK";
    case grpc::StatusCode::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::StatusCode::CANCELLED: return "CANCELLED";
    case grpc::StatusCode::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    default: return "INTERNAL";
  }
}

}  // namespace

grpc::Status MotionSmootherService::Smooth(grpc::ServerContext* context,
                                           const v1::SmoothRequest* request,
                                           v1::SmoothResponse* response) {
  const auto start = std::chrono::steady_clock::now();
  int64_t frames = 0;
  for (const v1::Track& t : request->tracks()) frames += t.time_size();
  auto finish = [&](grpc::Status status) {
    std::fprintf(stderr, "posefair-server: Smooth tracks=%d frames=%lld %.3f ms %s%s%s\n",
                 request->tracks_size(), static_cast<long long>(frames),
                 std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                           start)
                     .count(),
                 CodeName(status.error_code()), status.ok() ? "" : ": ",
                 status.error_message().c_str());
    return status;
  };
  if (request->tracks_size() > limits_.max_tracks_per_request) {
    return finish(grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat(request->tracks_size(), " tracks in one request; the limit is ",
                     limits_.max_tracks_per_request)));
  }
  if (frames > limits_.max_frames_per_request) {
    return finish(grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat(frames, " frames in one request; the limit is ",
                     limits_.max_frames_per_request, " (use SmoothChunked for long captures)")));
  }

  SmoothingOptions options = FromProto(request->options());
  const auto deadline = context->raw_deadline();
  options.cancelled = [context, deadline] {
    return context->IsCancelled() ||
           gpr_time_cmp(gpr_now(deadline.clock_type), deadline) >= 0;
  };
  const int n = request->tracks_size();
  std::vector<TrackOutput> outputs(n);
  for (int i = 0; i < n; ++i) {
    outputs[i] = PrepareOutput(request->tracks(i), *response->add_tracks());
  }
  std::vector<absl::StatusOr<TrackSummary>> results(n, absl::UnknownError("not run"));
  std::vector<std::function<void()>> jobs;
  for (int i = 0; i < n; ++i) {
    jobs.push_back([&, i] {
      results[i] = SmoothTrack(ViewOf(request->tracks(i)), options, outputs[i]);
    });
  }
  pool_.RunAll(std::move(jobs));

  for (int i = 0; i < n; ++i) {
    const std::string& name = request->tracks(i).name();
    if (!results[i].ok()) {
      response->Clear();
      const absl::Status& s = results[i].status();
      if (s.code() == absl::StatusCode::kCancelled) {
        const bool expired = gpr_time_cmp(gpr_now(deadline.clock_type), deadline) >= 0;
        return finish(grpc::Status(
            expired ? grpc::StatusCode::DEADLINE_EXCEEDED : grpc::StatusCode::CANCELLED,
            expired ? "deadline exceeded while smoothing" : "call cancelled while smoothing"));
      }
      return finish(grpc::Status(ToGrpc(s.code()),
                                 absl::StrCat("track \"", name, "\" (index ", i, "): ",
                                              s.message())));
    }
    *response->add_diagnostics() = ToProto(name, *results[i]);
  }
  return finish(grpc::Status::OK);
}

}  // namespace posefair
