// The service's Prometheus metrics (prometheus-cpp): what the handlers count as calls end,
// and what is read off the process and the service when Prometheus scrapes.
#ifndef POSEFAIR_SERVER_SERVICE_METRICS_H_
#define POSEFAIR_SERVER_SERVICE_METRICS_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/call_metrics.h"

namespace prometheus {
class Exposer;
class Registry;
}  // namespace prometheus

namespace posefair {

// Every metric is documented in docs/operations.md ("Metrics"). Labels have bounded values
// only: the RPC, the status code, the curve, the limit's flag; never a track name or a peer.
//
// Example:
//   ServiceMetrics metrics;
//   metrics.SetServiceState({[&] { return service.in_flight(); }, ...});
//   ASSIGN_OR_RETURN(auto endpoint, metrics.Serve("127.0.0.1:9090"));
//   service.set_metrics(&metrics);
class ServiceMetrics final : public CallMetrics {
 public:
  ServiceMetrics();
  ~ServiceMetrics() override;
  ServiceMetrics(const ServiceMetrics&) = delete;
  ServiceMetrics& operator=(const ServiceMetrics&) = delete;

  // Read at each scrape; unset ones are not exported.
  struct ServiceState {
    std::function<int()> calls_in_flight;       // batch calls and streams admitted
    std::function<int()> max_concurrent_calls;  // the batch-call limit
    std::function<int()> open_streams;
    std::function<int()> max_streams;
    std::function<size_t()> queued_jobs;  // the call pool's queue
    std::function<bool()> draining;
  };
  void SetServiceState(ServiceState state);

  // A call ended: requests_total and request_duration_seconds by RPC and code, frames in and
  // out, and for RESOURCE_EXHAUSTED the refusal by the limit its message names.
  void CallEnded(const char* rpc, const grpc::Status& status, double seconds, int64_t frames_in,
                 int64_t frames_out) override;
  // A track was smoothed: solve time, iterations, non-converged solves, automatic choices and
  // outliers, per curve.
  void TrackSmoothed(const TrackSummary& summary) override;
  // A stream response's per-track lag and pending frames.
  void StreamStats(const v1::StreamStats& stats) override;

  // The text exposition of every metric, as a scrape gets it.
  std::string Exposition() const;

  // Serves /metrics on `listen` (HOST:PORT; port 0 picks one) until the result is destroyed;
  // the metrics must outlive it. UNAVAILABLE when the address cannot be bound.
  absl::StatusOr<std::unique_ptr<prometheus::Exposer>> Serve(const std::string& listen);

  // The limit a RESOURCE_EXHAUSTED message names by its flag ("... (--max_streams)" ->
  // "max_streams"), or "other".
  static std::string RefusedLimit(const std::string& message);

 private:
  struct Families;
  class ScrapeCollector;
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<Families> families_;
  std::shared_ptr<ScrapeCollector> scrape_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_SERVICE_METRICS_H_
