// SmoothStream on gRPC's callback API: one reactor per call that reads a request, smooths it,
// writes what became final and only then reads again, so flow control reaches the client.
#ifndef POSEFAIR_SERVER_SMOOTH_STREAM_REACTOR_H_
#define POSEFAIR_SERVER_SMOOTH_STREAM_REACTOR_H_

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>

#include "grpcpp/grpcpp.h"
#include "posefair/v1/posefair.grpc.pb.h"
#include "server/call_support.h"
#include "server/idle_watchdog.h"
#include "server/stream_session.h"

namespace posefair {

// Why callbacks: with the sync API every message cost two thread hand-offs on each side, and
// at 16 streams x 1 kHz those hand-offs alone took most of this 2-core machine. At most one
// read or one write is outstanding at a time. The idle watchdog is the one other caller; a
// mutex orders it with the reactions.
class SmoothStreamReactor final
    : public grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>,
      public IdleWatchdog::Watched {
 public:
  // Starts the call (or ends it at once with `admitted` when that is not OK: draining,
  // unauthenticated, too many streams); deletes itself when done, and then gives back
  // `stream_slot` (a count of open streams) when not null. `in_flight` counts it until then. Once
  // `draining` turns true mid-stream, the next message's frames and every pending one are flushed
  // back and the stream ends with UNAVAILABLE: the client reconnects elsewhere, and every frame the
  // server read came back.
  SmoothStreamReactor(grpc::CallbackServerContext* context, const StreamLimits& limits,
                      std::atomic<int>& in_flight, const std::atomic<bool>& draining,
                      const CallReporting& reporting, const grpc::Status& admitted, std::atomic<int>* stream_slot,
                      IdleWatchdog* watchdog);

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnDone() override;
  // Ends the stream if its client has been silent for the whole idle limit (the watchdog's
  // thread, a few times per limit).
  void CheckIdle(std::chrono::steady_clock::time_point now) override;

 private:
  void ReadNext();
  // Writes the next queued response, or when none is left ends the call or reads again.
  void WriteNext();
  void End(const grpc::Status& status);

  grpc::CallbackServerContext* context_;
  const gpr_timespec deadline_;
  const StreamLimits limits_;
  std::atomic<int>& in_flight_;
  const std::atomic<bool>& draining_;
  std::atomic<int>* stream_slot_;
  CallLog log_;
  CallMetrics* const metrics_;  // null: none
  v1::StreamRequest request_;
  v1::StreamResponse response_;
  std::unique_ptr<StreamSession> session_;
  int64_t messages_ = 0;
  std::chrono::steady_clock::time_point received_;
  grpc::Status after_writes_;  // how the call ends once the queue is written
  bool ending_ = false;        // after_writes_ is set: no more reads
  bool ended_ = false;
  bool reading_ = false;    // a read is outstanding
  bool timed_out_ = false;  // ending for idleness, possibly with that read outstanding
  std::chrono::steady_clock::time_point read_started_;
  IdleWatchdog* watchdog_;  // null: no idle limit
  std::mutex mu_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_SMOOTH_STREAM_REACTOR_H_
