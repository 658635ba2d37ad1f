// What the service reports to a metrics backend as calls end (ServiceMetrics in
// service_metrics.h is the Prometheus one); the service itself links no backend.
#ifndef POSEFAIR_SERVER_CALL_METRICS_H_
#define POSEFAIR_SERVER_CALL_METRICS_H_

#include <cstdint>

#include "core/batch/summary.h"
#include "grpcpp/grpcpp.h"
#include "posefair/v1/posefair.pb.h"

namespace posefair {

// Called from the handlers' threads, concurrently: implementations must be thread-safe.
class CallMetrics {
 public:
  virtual ~CallMetrics() = default;
  // A call ended with `status` after `seconds`, having received and sent back those frames.
  virtual void CallEnded(const char* rpc, const grpc::Status& status, double seconds,
                         int64_t frames_in, int64_t frames_out) = 0;
  // A batch call smoothed one track.
  virtual void TrackSmoothed(const TrackSummary& summary) = 0;
  // A stream sent a response with these per-track stats.
  virtual void StreamStats(const v1::StreamStats& stats) = 0;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_CALL_METRICS_H_
