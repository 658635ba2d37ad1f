// SmoothChunked on gRPC's callback API: reads chunks until the client half-closes, solves on
// the service's call threads, writes the reply chunks one at a time. An idle call holds no
// thread, and one that sends nothing for the idle limit ends.
#ifndef POSEFAIR_SERVER_SMOOTH_CHUNKED_REACTOR_H_
#define POSEFAIR_SERVER_SMOOTH_CHUNKED_REACTOR_H_

#include <chrono>
#include <functional>
#include <mutex>
#include <vector>

#include "grpcpp/grpcpp.h"
#include "posefair/v1/posefair.grpc.pb.h"
#include "server/call_support.h"
#include "server/chunk_gatherer.h"
#include "server/idle_watchdog.h"
#include "server/limits.h"
#include "server/worker_pool.h"

namespace posefair {

// What the reactor needs of the service, and nothing more.
struct ChunkedCallDeps {
  const ServiceLimits* limits;
  WorkerPool* calls;       // runs the solve
  IdleWatchdog* watchdog;  // null: no idle limit
  // Smooths the gathered tracks (the service's SmoothTracks for this call's context).
  std::function<grpc::Status(const v1::SmoothingOptions&, const std::vector<const v1::Track*>&,
                             const std::vector<v1::Track*>&, std::vector<v1::TrackDiagnostics>&)>
      smooth;
  // Runs once as the call finishes, before its status is sent (gives back its budget slot, so a
  // client that saw the status finds the slot free).
  std::function<void()> on_finish;
  // Runs once when the call is done (its reactor is about to go).
  std::function<void()> on_done;
};

// Class invariant: at most one read or one write is outstanding; after End, nothing new
// starts. mu_ orders the reactions, the watchdog and the solve's completion.
class SmoothChunkedReactor final : public grpc::ServerBidiReactor<v1::SmoothChunk, v1::SmoothChunk>,
                                   public IdleWatchdog::Watched {
 public:
  // Starts the call, or ends it at once with `admitted` when that is not OK. Deletes itself
  // when done.
  SmoothChunkedReactor(grpc::CallbackServerContext* context, ChunkedCallDeps deps,
                       const CallReporting& reporting,
                       const grpc::Status& admitted);

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnDone() override;
  void CheckIdle(std::chrono::steady_clock::time_point now) override;

 private:
  void ReadNext();
  void Solve();  // on a call thread
  void WriteNext();
  void End(const grpc::Status& status);

  grpc::CallbackServerContext* context_;
  const gpr_timespec deadline_;
  ChunkedCallDeps deps_;
  CallLog log_;
  ChunkGatherer gatherer_;
  v1::SmoothChunk chunk_;
  int64_t index_ = 0;
  std::vector<v1::Track> results_;
  std::vector<v1::TrackDiagnostics> diagnostics_;
  ChunkReplies replies_{&results_, &diagnostics_};
  v1::SmoothChunk reply_;
  bool reading_ = false;
  bool ended_ = false;
  std::chrono::steady_clock::time_point read_started_;
  std::mutex mu_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_SMOOTH_CHUNKED_REACTOR_H_
