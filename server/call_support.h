// What every handler of the service shares: the one log line per call, absl -> gRPC status
// codes, deadlines, and the answer of a draining server.
#ifndef POSEFAIR_SERVER_CALL_SUPPORT_H_
#define POSEFAIR_SERVER_CALL_SUPPORT_H_

#include <chrono>
#include <cstdint>

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/grpcpp.h"

namespace posefair {

grpc::StatusCode ToGrpc(absl::StatusCode code);
// "OK", "INVALID_ARGUMENT", ...: the code as logs and metric labels spell it.
const char* StatusCodeName(grpc::StatusCode code);
grpc::Status FromAbsl(const absl::Status& status);

// True once `deadline` (a call's raw deadline) has passed.
bool Expired(const gpr_timespec& deadline);

// How a call that stopped early ends: DEADLINE_EXCEEDED once `deadline` has passed, else
// CANCELLED (the client cancelled).
grpc::Status Stopped(const gpr_timespec& deadline);

// UNAVAILABLE: the server is shutting down (clients retry elsewhere).
grpc::Status Draining();

class CallMetrics;

// The format of the per-call log line: `text` (one readable line) or `json` (one JSON object
// per line, for log collectors).
enum class LogFormat { kText, kJson };
absl::StatusOr<LogFormat> LogFormatFromName(absl::string_view name);

// How calls are reported; set on the service before it starts.
struct CallReporting {
  // One line per call on stderr (off for the CLI's in-process service: its user wants the
  // summary).
  bool log_calls = true;
  LogFormat format = LogFormat::kText;
  // Counted as calls end when not null; must outlive the service.
  CallMetrics* metrics = nullptr;
};

// The metadata key of a call's request id, both ways: the client's, or one the server makes,
// is sent back in the response's trailing metadata and printed in the call's log line.
// Trailing, not initial: initial metadata commits a call, and gRPC's retry policy no longer
// retries a committed call that a draining server refused.
inline constexpr char kRequestIdKey[] = "x-request-id";

// The client's request id when it is 1-128 printable ASCII characters without spaces, else a
// new random one (16 hex digits).
std::string RequestIdOf(const grpc::ServerContextBase& context);

// One call's report: its log line (method, request id, peer, tracks, frames in and out,
// durations, status) and its metrics, written once by Finish.
class CallLog {
 public:
  // Adds the request id to the response's trailing metadata, so it must be built before the
  // call's status is sent.
  CallLog(const char* method, grpc::ServerContextBase& context, const CallReporting& reporting);
  void Count(int tracks, int64_t frames) {
    tracks_ += tracks;
    frames_in_ += frames;
  }
  void CountOut(int64_t frames) { frames_out_ += frames; }
  void AddSolveSeconds(double seconds) { solve_seconds_ += seconds; }
  const std::string& request_id() const { return request_id_; }
  // Writes the line and counts the call; returns `status` so handlers can
  // `return log.Finish(...)`.
  grpc::Status Finish(grpc::Status status) const;

 private:
  void WriteText(const grpc::Status& status, double seconds) const;
  void WriteJson(const grpc::Status& status, double seconds) const;

  const char* method_;
  const CallReporting reporting_;
  const std::string request_id_;
  const std::string peer_;
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  int tracks_ = 0;
  int64_t frames_in_ = 0;
  int64_t frames_out_ = 0;
  double solve_seconds_ = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_CALL_SUPPORT_H_
