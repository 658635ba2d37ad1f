// The posefair.v1.MotionSmoother service: small handlers that check limits, convert with the
// codec, run the core per track on the shared pool and map errors to gRPC status codes.
#ifndef POSEFAIR_SERVER_MOTION_SMOOTHER_SERVICE_H_
#define POSEFAIR_SERVER_MOTION_SMOOTHER_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "posefair/v1/posefair.grpc.pb.h"
#include "server/idle_watchdog.h"
#include "server/limits.h"
#include "server/token_authenticator.h"
#include "server/worker_pool.h"

namespace posefair {

// Smooth and SmoothChunked on the sync API (a thread per call, the solve on the pool);
// SmoothStream on the callback API (smooth_stream_reactor.h).
class MotionSmootherService final
    : public v1::MotionSmoother::WithCallbackMethod_SmoothStream<v1::MotionSmoother::Service> {
 public:
  // `pool` smooths the tracks of each request in parallel; it must outlive the service.
  MotionSmootherService(WorkerPool& pool, ServiceLimits limits);

  grpc::Status Smooth(grpc::ServerContext* context, const v1::SmoothRequest* request,
                      v1::SmoothResponse* response) override;

  grpc::Status SmoothChunked(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::SmoothChunk, v1::SmoothChunk>* stream) override;

  // Live smoothing; see the proto. Frames are read, smoothed and written back in turn, so a
  // client that stops reading stops the server reading too (gRPC flow control), and nothing
  // queues without bound.
  grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>* SmoothStream(
      grpc::CallbackServerContext* context) override;

  // Calls inside a handler right now; a draining server waits for this to reach 0.
  int in_flight() const { return in_flight_.load(); }
  // From now on new calls get UNAVAILABLE ("shutting down") at once, so clients retry
  // elsewhere while the calls already in flight finish.
  void StartDraining() { draining_ = true; }
  // One line per call on stderr (default on); set before the server starts.
  void set_log_calls(bool on) { log_calls_ = on; }
  // Calls must carry one of its tokens (UNAUTHENTICATED otherwise); null (default): open.
  // It must outlive the service; set before the server starts.
  void set_authenticator(const TokenAuthenticator* a) { authenticator_ = a; }

 private:
  // Counts a handler for in_flight() while it runs.
  class InFlight {
   public:
    explicit InFlight(std::atomic<int>& n) : n_(n) { ++n_; }
    ~InFlight() { --n_; }

   private:
    std::atomic<int>& n_;
  };
  std::atomic<int> in_flight_{0};
  std::atomic<int> open_streams_{0};
  // Looks at the open streams four times per idle limit (its thread starts with the first).
  std::unique_ptr<IdleWatchdog> idle_watchdog_;
  std::atomic<bool> draining_{false};
  bool log_calls_ = true;
  const TokenAuthenticator* authenticator_ = nullptr;

  // OK, or why a new call is refused: draining (UNAVAILABLE) or its token (UNAUTHENTICATED).
  grpc::Status Admit(const grpc::ServerContextBase& context) const;

  // Smooths in[i] into out[i] in parallel; diagnostics in the same order. The first failing
  // track decides the status (its name and index in the message).
  grpc::Status SmoothTracks(grpc::ServerContext* context, const v1::SmoothingOptions& options,
                            const std::vector<const v1::Track*>& in,
                            const std::vector<v1::Track*>& out,
                            std::vector<v1::TrackDiagnostics>& diagnostics);

  WorkerPool& pool_;
  ServiceLimits limits_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_MOTION_SMOOTHER_SERVICE_H_
