// What every handler of the service shares: the one log line per call, absl -> gRPC status
// codes, deadlines, and the answer of a draining server.
#ifndef POSEFAIR_SERVER_CALL_SUPPORT_H_
#define POSEFAIR_SERVER_CALL_SUPPORT_H_

#include <chrono>
#include <cstdint>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"

namespace posefair {

grpc::StatusCode ToGrpc(absl::StatusCode code);
grpc::Status FromAbsl(const absl::Status& status);

// True once `deadline` (a call's raw deadline) has passed.
bool Expired(const gpr_timespec& deadline);

// How a call that stopped early ends: DEADLINE_EXCEEDED once `deadline` has passed, else
// CANCELLED (the client cancelled).
grpc::Status Stopped(const gpr_timespec& deadline);

// UNAVAILABLE: the server is shutting down (clients retry elsewhere).
grpc::Status Draining();

// One log line per call on stderr: method, tracks, frames, duration, status.
class CallLog {
 public:
  // A disabled log writes nothing (the CLI's in-process service: its user wants the summary).
  CallLog(const char* method, bool enabled) : method_(method), enabled_(enabled) {}
  void Count(int tracks, int64_t frames) {
    tracks_ += tracks;
    frames_ += frames;
  }
  // Writes the line; returns `status` so handlers can `return log.Finish(...)`.
  grpc::Status Finish(grpc::Status status) const;

 private:
  const char* method_;
  bool enabled_;
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  int tracks_ = 0;
  int64_t frames_ = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_CALL_SUPPORT_H_
