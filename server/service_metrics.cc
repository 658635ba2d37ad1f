// ServiceMetrics on prometheus-cpp: counters and histograms updated as calls end, gauges read
// off the service and /proc at scrape time by one Collectable.
#include "server/service_metrics.h"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <dirent.h>
#include <exception>
#include <fstream>
#include <mutex>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "prometheus/collectable.h"
#include "prometheus/counter.h"
#include "prometheus/exposer.h"
#include "prometheus/family.h"
#include "prometheus/histogram.h"
#include "prometheus/metric_family.h"
#include "prometheus/registry.h"
#include "prometheus/text_serializer.h"
#include "server/call_support.h"
#include "server/listener_watchdog.h"

namespace posefair {
namespace {

using prometheus::Counter;
using prometheus::Family;
using prometheus::Histogram;

// Exponential buckets from `start`, each `factor` times the last.
Histogram::BucketBoundaries Exponential(double start, double factor, int count) {
  Histogram::BucketBoundaries b;
  for (double v = start; count-- > 0; v *= factor) b.push_back(v);
  return b;
}

prometheus::MetricFamily Gauge(const std::string& name, const std::string& help, double value,
                               prometheus::MetricType type = prometheus::MetricType::Gauge) {
  prometheus::MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = type;
  prometheus::ClientMetric m;
  if (type == prometheus::MetricType::Counter) {
    m.counter.value = value;
  } else {
    m.gauge.value = value;
  }
  f.metric.push_back(m);
  return f;
}

// /proc/self/stat after the command's closing parenthesis, split into fields (field 3 first).
std::vector<std::string> ProcStat() {
  std::ifstream in("/proc/self/stat");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return {};
  return absl::StrSplit(text.substr(close + 2), ' ', absl::SkipEmpty());
}

double BootTimeSeconds() {
  std::ifstream in("/proc/stat");
  for (std::string key; in >> key;) {
    if (key == "btime") {
      double t = 0;
      in >> t;
      return t;
    }
  }
  return 0;
}

int OpenFds() {
  DIR* dir = opendir("/proc/self/fd");
  if (dir == nullptr) return 0;
  int count = 0;
  while (readdir(dir) != nullptr) ++count;
  closedir(dir);
  return count - 3;  // ".", ".." and the directory's own descriptor
}

// The process metrics every Prometheus client exports, from /proc (Linux).
void CollectProcess(std::vector<prometheus::MetricFamily>& out) {
  const std::vector<std::string> stat = ProcStat();  // stat[k] is field k + 3 of proc(5)
  const double ticks = static_cast<double>(sysconf(_SC_CLK_TCK));
  if (stat.size() > 19 && ticks > 0) {
    const double cpu = (std::stod(stat[11]) + std::stod(stat[12])) / ticks;  // utime + stime
    out.push_back(Gauge("process_cpu_seconds_total", "User and system CPU time spent, seconds.",
                        cpu, prometheus::MetricType::Counter));
    out.push_back(Gauge("process_threads", "Threads of the process.", std::stod(stat[17])));
    out.push_back(Gauge("process_start_time_seconds",
                        "Start of the process since the Unix epoch, seconds.",
                        BootTimeSeconds() + std::stod(stat[19]) / ticks));
  }
  out.push_back(Gauge("process_resident_memory_bytes", "Resident memory size, bytes.",
                      static_cast<double>(ResidentBytes())));
  out.push_back(Gauge("process_open_fds", "Open file descriptors.", OpenFds()));
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) == 0) {
    out.push_back(Gauge("process_max_fds", "The soft limit on open file descriptors.",
                        static_cast<double>(limit.rlim_cur)));
  }
}

}  // namespace

struct ServiceMetrics::Families {
  explicit Families(prometheus::Registry& r)
      : requests(prometheus::BuildCounter()
                     .Name("posefair_requests_total")
                     .Help("Calls ended, by RPC and gRPC status code.")
                     .Register(r)),
        duration(prometheus::BuildHistogram()
                     .Name("posefair_request_duration_seconds")
                     .Help("Call duration from admission to status, by RPC, seconds.")
                     .Register(r)),
        frames(prometheus::BuildCounter()
                   .Name("posefair_frames_total")
                   .Help("Frames received (direction=in) and sent back (out), by RPC.")
                   .Register(r)),
        solve(prometheus::BuildHistogram()
                  .Name("posefair_solve_seconds")
                  .Help("Wall time of one curve's solve (one track of a batch call), seconds.")
                  .Register(r)),
        iterations(prometheus::BuildCounter()
                       .Name("posefair_solver_iterations_total")
                       .Help("Solver iterations of batch solves, by curve.")
                       .Register(r)),
        not_converged(prometheus::BuildCounter()
                          .Name("posefair_solves_not_converged_total")
                          .Help("Batch curve solves that ended other than CONVERGENCE.")
                          .Register(r)),
        automatic(prometheus::BuildCounter()
                      .Name("posefair_automatic_choices_total")
                      .Help("Curves whose weight GCV chose, by curve and search bound.")
                      .Register(r)),
        outliers(prometheus::BuildCounter()
                     .Name("posefair_outliers_total")
                     .Help("Frames the robust loss treated as outliers, by curve.")
                     .Register(r)),
        stream_lag(prometheus::BuildHistogram()
                       .Name("posefair_stream_lag_seconds")
                       .Help("Per-track lag of stream responses (newest in - newest out), s.")
                       .Register(r)),
        stream_pending(prometheus::BuildHistogram()
                           .Name("posefair_stream_pending_frames")
                           .Help("Per-track frames in but not yet out, at stream responses.")
                           .Register(r)),
        refusals(prometheus::BuildCounter()
                     .Name("posefair_refusals_total")
                     .Help("Calls refused with RESOURCE_EXHAUSTED, by the limit's flag.")
                     .Register(r)),
        auth_failures(prometheus::BuildCounter()
                          .Name("posefair_authentication_failures_total")
                          .Help("Calls refused with UNAUTHENTICATED.")
                          .Register(r)) {}

  Family<Counter>& requests;
  Family<Histogram>& duration;
  Family<Counter>& frames;
  Family<Histogram>& solve;
  Family<Counter>& iterations;
  Family<Counter>& not_converged;
  Family<Counter>& automatic;
  Family<Counter>& outliers;
  Family<Histogram>& stream_lag;
  Family<Histogram>& stream_pending;
  Family<Counter>& refusals;
  Family<Counter>& auth_failures;
  // Bucket bounds, built once (Add reads them only when it creates a series).
  const Histogram::BucketBoundaries duration_buckets = Exponential(0.0005, 2, 18);
  const Histogram::BucketBoundaries solve_buckets = Exponential(1e-5, 2, 22);
  const Histogram::BucketBoundaries lag_buckets = Exponential(0.001, 2, 14);
  const Histogram::BucketBoundaries pending_buckets = Exponential(1, 2, 16);
};

// The gauges read at scrape time: the service's state and the process's.
class ServiceMetrics::ScrapeCollector : public prometheus::Collectable {
 public:
  void Set(ServiceState state) {
    std::lock_guard<std::mutex> lock(mu_);
    state_ = std::move(state);
  }

  std::vector<prometheus::MetricFamily> Collect() const override {
    std::vector<prometheus::MetricFamily> out;
    std::lock_guard<std::mutex> lock(mu_);
    auto add = [&out](const auto& read, const char* name, const char* help) {
      if (read) out.push_back(Gauge(name, help, static_cast<double>(read())));
    };
    add(state_.calls_in_flight, "posefair_calls_in_flight", "Calls admitted and not yet ended.");
    add(state_.max_concurrent_calls, "posefair_max_concurrent_calls",
        "The limit on batch calls in flight (--max_concurrent_rpcs).");
    add(state_.open_streams, "posefair_active_streams", "SmoothStream calls open.");
    add(state_.max_streams, "posefair_max_streams", "The limit on open streams (--max_streams).");
    add(state_.queued_jobs, "posefair_queued_jobs",
        "Batch solves queued for a call thread (saturation when it grows).");
    add(state_.draining, "posefair_draining", "1 while the server drains (SIGTERM), else 0.");
    CollectProcess(out);
    return out;
  }

 private:
  mutable std::mutex mu_;
  ServiceState state_;
};

ServiceMetrics::ServiceMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      families_(std::make_unique<Families>(*registry_)),
      scrape_(std::make_shared<ScrapeCollector>()) {
  // Series that rules read exist from the start, at 0.
  families_->auth_failures.Add({});
  for (const char* curve : {"position", "orientation"}) families_->not_converged.Add({{"curve", curve}});
}

ServiceMetrics::~ServiceMetrics() = default;

void ServiceMetrics::SetServiceState(ServiceState state) { scrape_->Set(std::move(state)); }

std::string ServiceMetrics::RefusedLimit(const std::string& message) {
  const size_t at = message.rfind("(--");
  if (at == std::string::npos) return "other";
  const size_t end = message.find(')', at);
  if (end == std::string::npos) return "other";
  return message.substr(at + 3, end - at - 3);
}

void ServiceMetrics::CallEnded(const char* rpc, const grpc::Status& status, double seconds,
                               int64_t frames_in, int64_t frames_out) {
  const grpc::StatusCode code = status.error_code();
  families_->requests.Add({{"rpc", rpc}, {"code", StatusCodeName(code)}}).Increment();
  families_->duration.Add({{"rpc", rpc}}, families_->duration_buckets).Observe(seconds);
  families_->frames.Add({{"rpc", rpc}, {"direction", "in"}})
      .Increment(static_cast<double>(frames_in));
  families_->frames.Add({{"rpc", rpc}, {"direction", "out"}})
      .Increment(static_cast<double>(frames_out));
  if (code == grpc::StatusCode::RESOURCE_EXHAUSTED) {
    families_->refusals.Add({{"limit", RefusedLimit(status.error_message())}}).Increment();
  }
  if (code == grpc::StatusCode::UNAUTHENTICATED) families_->auth_failures.Add({}).Increment();
}

void ServiceMetrics::TrackSmoothed(const TrackSummary& summary) {
  for (const auto& [curve, c] : {std::pair<const char*, const CurveSummary*>{
                                     "position", &summary.position},
                                 std::pair<const char*, const CurveSummary*>{
                                     "orientation", &summary.orientation}}) {
    if (!c->present) continue;
    families_->solve.Add({{"curve", curve}}, families_->solve_buckets)
        .Observe(c->solve_seconds);
    families_->iterations.Add({{"curve", curve}}).Increment(c->iterations);
    if (!c->converged) families_->not_converged.Add({{"curve", curve}}).Increment();
    if (c->weight_choice == WeightChoice::kAutomatic) {
      families_->automatic
          .Add({{"curve", curve}, {"bound", SearchBoundName(c->search_bound)}})
          .Increment();
    }
    families_->outliers.Add({{"curve", curve}}).Increment(static_cast<double>(c->outliers));
  }
}

void ServiceMetrics::StreamStats(const v1::StreamStats& stats) {
  for (const v1::TrackStreamStats& t : stats.tracks()) {
    families_->stream_lag.Add({}, families_->lag_buckets).Observe(t.lag_seconds());
    families_->stream_pending.Add({}, families_->pending_buckets)
        .Observe(static_cast<double>(t.pending_frames()));
  }
}

std::string ServiceMetrics::Exposition() const {
  std::vector<prometheus::MetricFamily> all = registry_->Collect();
  std::vector<prometheus::MetricFamily> scraped = scrape_->Collect();
  all.insert(all.end(), scraped.begin(), scraped.end());
  return prometheus::TextSerializer().Serialize(all);
}

absl::StatusOr<std::unique_ptr<prometheus::Exposer>> ServiceMetrics::Serve(
    const std::string& listen) {
  std::unique_ptr<prometheus::Exposer> exposer;
  try {  // civetweb reports a failed bind by exception; it stops here
    exposer = std::make_unique<prometheus::Exposer>(listen, 1);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("--metrics_listen ", listen, ": ", e.what()));
  }
  exposer->RegisterCollectable(registry_);
  exposer->RegisterCollectable(scrape_);
  return exposer;
}

}  // namespace posefair
