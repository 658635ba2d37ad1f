// The posefair.v1.MotionSmoother service: small handlers that check limits, convert with the
// codec, run the core per track on the shared pool and map errors to gRPC status codes.
#ifndef POSEFAIR_SERVER_MOTION_SMOOTHER_SERVICE_H_
#define POSEFAIR_SERVER_MOTION_SMOOTHER_SERVICE_H_

#include <atomic>
#include <chrono>
#include <functional>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/batch/track.h"
#include "posefair/v1/posefair.grpc.pb.h"
#include "server/call_budget.h"
#include "server/call_support.h"
#include "server/idle_watchdog.h"
#include "server/limits.h"
#include "server/call_metrics.h"
#include "server/token_authenticator.h"
#include "server/worker_pool.h"

namespace posefair {

// Every method on gRPC's callback API, so an idle or slow call holds no thread: Smooth and
// SmoothChunked solve on the service's call threads (at most max_concurrent_calls in flight,
// max_calls_per_peer from one address), SmoothStream on gRPC's (smooth_stream_reactor.h).
class MotionSmootherService final : public v1::MotionSmoother::CallbackService {
 public:
  // `pool` smooths the tracks of each request in parallel; it must outlive the service.
  MotionSmootherService(WorkerPool& pool, ServiceLimits limits);

  grpc::ServerUnaryReactor* Smooth(grpc::CallbackServerContext* context,
                                   const v1::SmoothRequest* request,
                                   v1::SmoothResponse* response) override;

  // Chunks are read as they come; a call silent for the idle limit ends (DEADLINE_EXCEEDED).
  grpc::ServerBidiReactor<v1::SmoothChunk, v1::SmoothChunk>* SmoothChunked(
      grpc::CallbackServerContext* context) override;

  // Live smoothing; see the proto. Frames are read, smoothed and written back in turn, so a
  // client that stops reading stops the server reading too (gRPC flow control), and nothing
  // queues without bound.
  grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>* SmoothStream(
      grpc::CallbackServerContext* context) override;

  // Calls admitted and not yet finished; a draining server waits for this to reach 0.
  int in_flight() const { return in_flight_.load(); }
  // From now on new calls get UNAVAILABLE ("shutting down") at once, so clients retry
  // elsewhere while the calls already in flight finish.
  void StartDraining() { draining_ = true; }
  // One line per call on stderr (default on), in text or JSON; set before the server starts.
  void set_log_calls(bool on) { reporting_.log_calls = on; }
  void set_log_format(LogFormat format) { reporting_.format = format; }
  // Calls, solves and streams are counted into `metrics` (null: none); it must outlive the
  // service. Set before the server starts.
  void set_metrics(CallMetrics* metrics) { reporting_.metrics = metrics; }
  // The service's state as the metrics read it at each scrape.
  int open_streams() const { return open_streams_.load(); }
  const ServiceLimits& limits() const { return limits_; }
  size_t queued_calls() { return calls_.queued(); }
  bool draining() const { return draining_.load(); }
  // Calls must carry one of its tokens (UNAUTHENTICATED otherwise); null (default): open.
  // It must outlive the service; set before the server starts.
  void set_authenticator(const TokenAuthenticator* a) { authenticator_ = a; }

  // Smooths `in` into `out` exactly as a Smooth call would (the per-track options rule, the
  // iteration limit, validation, pinned frames, tracks in parallel on the pool) for a client
  // in this process that holds its tracks already: no message is serialised, chunked or
  // copied. DEADLINE_EXCEEDED once `timeout` has passed.
  grpc::Status SmoothInProcess(const v1::SmoothingOptions& options,
                               const std::vector<const v1::Track*>& in,
                               const std::vector<v1::Track*>& out,
                               std::vector<v1::TrackDiagnostics>& diagnostics,
                               std::chrono::system_clock::time_point deadline);

  // A track smoothed in this process from the caller's own columns: `meta` gives its name,
  // pinned frames and options (its columns are not read), `columns` views its frames and
  // `out` is sized like them. The views must stay valid for the call.
  struct InProcessTrack {
    v1::Track meta;
    TrackView columns;
    TrackOutput out;
  };
  // The same as SmoothInProcess above without any message: the columns are read where they are
  // and the results written where the caller wants them.
  grpc::Status SmoothInProcess(const v1::SmoothingOptions& options,
                               const std::vector<InProcessTrack>& tracks,
                               std::vector<v1::TrackDiagnostics>& diagnostics,
                               std::chrono::system_clock::time_point deadline);

 private:
  // How a batch call stops early: `cancelled` is polled by the solver; `expired` tells a
  // passed deadline (DEADLINE_EXCEEDED) from a cancellation (CANCELLED).
  struct CallStop {
    std::function<bool()> cancelled;
    std::function<bool()> expired;
  };
  static CallStop StopOf(grpc::ServerContextBase* context);

  std::atomic<int> in_flight_{0};
  std::atomic<int> open_streams_{0};
  // Looks at the open streams four times per idle limit (its thread starts with the first).
  std::unique_ptr<IdleWatchdog> idle_watchdog_;
  std::atomic<bool> draining_{false};
  CallReporting reporting_;
  const TokenAuthenticator* authenticator_ = nullptr;

  // OK, or why a new call is refused: draining (UNAVAILABLE) or its token (UNAUTHENTICATED).
  grpc::Status Admit(const grpc::ServerContextBase& context) const;

  // One track's options (the request's with the track's over them) and pinned flags for its
  // `frames`; the error names the track where the fault is its own.
  grpc::Status TrackOptions(const CallStop& stop, const v1::SmoothingOptions& request,
                            const v1::Track& track, int64_t frames, size_t index,
                            SmoothingOptions& options, std::vector<uint8_t>& pinned) const;

  // One track of a batch: name, pins and options from `meta`, frames from `columns`.
  struct TrackJob {
    const v1::Track* meta;
    TrackView columns;
    TrackOutput out;
  };
  // Smooths every job in parallel; diagnostics in the same order. The first failing track
  // decides the status (its name and index in the message).
  grpc::Status SmoothJobs(const CallStop& stop, const v1::SmoothingOptions& options,
                          std::vector<TrackJob> jobs,
                          std::vector<v1::TrackDiagnostics>& diagnostics);
  // The jobs of proto tracks: in[i] smoothed into out[i].
  grpc::Status SmoothTracks(const CallStop& stop, const v1::SmoothingOptions& options,
                            const std::vector<const v1::Track*>& in,
                            const std::vector<v1::Track*>& out,
                            std::vector<v1::TrackDiagnostics>& diagnostics);

  // The body of Smooth, on a call thread.
  grpc::Status SmoothBody(grpc::ServerContextBase* context, const v1::SmoothRequest* request,
                          v1::SmoothResponse* response, CallLog& log);

  WorkerPool& pool_;
  ServiceLimits limits_;
  CallBudget budget_;
  WorkerPool calls_;  // runs the batch calls' solves; declared last, so it is joined first
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_MOTION_SMOOTHER_SERVICE_H_
