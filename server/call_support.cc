// The shared call helpers of call_support.h.
#include "server/call_support.h"

#include <algorithm>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "server/call_metrics.h"

namespace posefair {

const char* StatusCodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    default:
      return "UNKNOWN";
  }
}

grpc::StatusCode ToGrpc(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kInvalidArgument:
      return grpc::StatusCode::INVALID_ARGUMENT;
    case absl::StatusCode::kCancelled:
      return grpc::StatusCode::CANCELLED;
    case absl::StatusCode::kDeadlineExceeded:
      return grpc::StatusCode::DEADLINE_EXCEEDED;
    case absl::StatusCode::kResourceExhausted:
      return grpc::StatusCode::RESOURCE_EXHAUSTED;
    case absl::StatusCode::kFailedPrecondition:
      return grpc::StatusCode::FAILED_PRECONDITION;
    default:
      return grpc::StatusCode::INTERNAL;
  }
}

grpc::Status FromAbsl(const absl::Status& s) {
  return grpc::Status(ToGrpc(s.code()), std::string(s.message()));
}

bool Expired(const gpr_timespec& deadline) {
  return gpr_time_cmp(gpr_now(deadline.clock_type), deadline) >= 0;
}

grpc::Status Stopped(const gpr_timespec& deadline) {
  return Expired(deadline) ? grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "deadline exceeded")
                           : grpc::Status(grpc::StatusCode::CANCELLED, "call cancelled");
}

grpc::Status Draining() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down");
}

absl::StatusOr<LogFormat> LogFormatFromName(absl::string_view name) {
  if (name == "text") return LogFormat::kText;
  if (name == "json") return LogFormat::kJson;
  return absl::InvalidArgumentError(absl::StrCat("--log_format ", name, ": use text or json"));
}

std::string RequestIdOf(const grpc::ServerContextBase& context) {
  const auto& metadata = context.client_metadata();
  if (const auto it = metadata.find(kRequestIdKey); it != metadata.end()) {
    const absl::string_view id(it->second.data(), it->second.size());
    const bool printable = !id.empty() && id.size() <= 128 &&
                           std::all_of(id.begin(), id.end(), [](char c) { return c > ' ' && c < 127; });
    if (printable) return std::string(id);
  }
  thread_local std::mt19937_64 rng(std::random_device{}() ^
                                   std::hash<std::thread::id>()(std::this_thread::get_id()));
  return absl::StrFormat("%016x", rng());
}

CallLog::CallLog(const char* method, grpc::ServerContextBase& context,
                 const CallReporting& reporting)
    : method_(method),
      reporting_(reporting),
      request_id_(RequestIdOf(context)),
      peer_(context.peer()) {
  context.AddTrailingMetadata(kRequestIdKey, request_id_);
}

grpc::Status CallLog::Finish(grpc::Status status) const {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (reporting_.metrics != nullptr) {
    reporting_.metrics->CallEnded(method_, status, seconds, frames_in_, frames_out_);
  }
  if (!reporting_.log_calls) return status;
  if (reporting_.format == LogFormat::kJson) {
    WriteJson(status, seconds);
  } else {
    WriteText(status, seconds);
  }
  return status;
}

void CallLog::WriteText(const grpc::Status& status, double seconds) const {
  std::fprintf(stderr,
               "posefair-server: %s tracks=%d frames=%lld out=%lld %.3f ms solve=%.3f ms "
               "request_id=%s peer=%s %s%s%s\n",
               method_, tracks_, static_cast<long long>(frames_in_),
               static_cast<long long>(frames_out_), seconds * 1e3, solve_seconds_ * 1e3,
               request_id_.c_str(), peer_.c_str(), StatusCodeName(status.error_code()),
               status.ok() ? "" : ": ", status.error_message().c_str());
}

// One JSON object per line, encoded by protobuf's JSON printer (so strings are escaped as
// JSON requires, whatever a peer or a message holds).
void CallLog::WriteJson(const grpc::Status& status, double seconds) const {
  google::protobuf::Struct line;
  auto& f = *line.mutable_fields();
  f["time"].set_string_value(absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::Now(),
                                              absl::UTCTimeZone()));
  f["level"].set_string_value(status.ok() ? "info" : "warning");
  f["rpc"].set_string_value(method_);
  f["request_id"].set_string_value(request_id_);
  f["peer"].set_string_value(peer_);
  f["tracks"].set_number_value(tracks_);
  f["frames_in"].set_number_value(static_cast<double>(frames_in_));
  f["frames_out"].set_number_value(static_cast<double>(frames_out_));
  f["duration_ms"].set_number_value(seconds * 1e3);
  f["solve_ms"].set_number_value(solve_seconds_ * 1e3);
  f["code"].set_string_value(StatusCodeName(status.error_code()));
  f["message"].set_string_value(status.error_message());
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(line, &json).ok()) return;
  json += '\n';
  std::fwrite(json.data(), 1, json.size(), stderr);
}

}  // namespace posefair
