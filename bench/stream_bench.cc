// posefair_stream_bench: live smoothing figures. Per-frame work of the fixed-lag smoother and
// the 1-euro filter (and that it does not grow with the stream), quality on freiburg1_xyz
// with seeded noise beside batch, and the server's added latency with 16 streams at 1 kHz.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "client/live_stream.h"
#include "client/trajectory_file.h"
#include "core/live/fixed_lag_smoother.h"
#include "core/live/one_euro_filter.h"
#include "core/numerics/quaternion.h"
#include "core/batch/smoother.h"
#include "grpcpp/grpcpp.h"
#include "server/heap_retention.h"
#include "server/motion_smoother_service.h"
#include "tests/support/seeded_corruption.h"

namespace posefair {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Motion {
  std::vector<double> time, position, orientation;
  size_t frames() const { return time.size(); }
  StreamFrame Frame(size_t k) const {
    StreamFrame f;
    f.time = time[k];
    std::copy_n(&position[3 * k], 3, f.position.data());
    std::copy_n(&orientation[4 * k], 4, f.orientation.data());
    return f;
  }
};

// A head-like motion at `rate` Hz with 2 mm / 0.5 degree noise (times `noise`).
Motion Synthetic(size_t n, double rate, unsigned seed, double noise = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> pos(0, 0.002 * noise), ang(0, 0.5 * noise / kDeg);
  Motion m;
  for (size_t k = 0; k < n; ++k) {
    const double s = k / rate;
    m.time.push_back(s);
    for (double v : {0.3 * std::sin(1.1 * s), 0.2 * std::cos(0.7 * s), 1.5 + 0.05 * std::sin(3 * s)}) {
      m.position.push_back(v + pos(rng));
    }
    const Quat q = Exp(Vec3(0.8 * std::sin(0.9 * s), 0.5 * std::cos(1.3 * s), 0.6 * s)) *
                   Exp(Vec3(ang(rng), ang(rng), ang(rng)));
    for (double v : {q.w(), q.x(), q.y(), q.z()}) m.orientation.push_back(v);
  }
  return m;
}

// Pushes every frame and flushes; the output frames. `longest`: the longest single push, s.
std::vector<StreamFrame> RunAll(StreamSmoother& s, const Motion& m, double* longest = nullptr) {
  std::vector<StreamFrame> out;
  out.reserve(m.frames());
  double most = 0;
  for (size_t k = 0; k < m.frames(); ++k) {
    const double t = longest != nullptr ? Now() : 0;
    if (!s.Push(m.Frame(k), out).ok()) std::abort();
    if (longest != nullptr) most = std::max(most, Now() - t);
  }
  if (!s.Flush(out).ok() || out.size() != m.frames()) std::abort();
  if (longest != nullptr) *longest = most;
  return out;
}

std::unique_ptr<StreamSmoother> FixedLag(double lag, double cutoff_hz = 0) {
  FixedLagOptions o;
  o.lag_seconds = lag;
  if (cutoff_hz > 0) o.smoothing.position_cutoff_hz = o.smoothing.orientation_cutoff_hz = cutoff_hz;
  return *FixedLagSmoother::Create({true, true}, o);
}

std::unique_ptr<StreamSmoother> AutomaticFixedLag(double lag) {
  FixedLagOptions o;
  o.lag_seconds = lag;
  o.smoothing.automatic = true;
  return *FixedLagSmoother::Create({true, true}, o);
}

// The batch smoothing of the whole motion at a named cutoff (0: the default mode), as stream
// frames.
std::vector<StreamFrame> BatchAt(const Motion& m, double cutoff_hz) {
  SmoothingOptions at;
  if (cutoff_hz > 0) at.position_cutoff_hz = at.orientation_cutoff_hz = cutoff_hz;
  Motion out = m;
  if (!SmoothTrack(TrackView{m.time, m.position, m.orientation, {}, {}}, at,
                   TrackOutput{absl::MakeSpan(out.position), absl::MakeSpan(out.orientation)})
           .ok()) {
    std::abort();
  }
  std::vector<StreamFrame> frames;
  for (size_t k = 0; k < out.frames(); ++k) frames.push_back(out.Frame(k));
  return frames;
}

std::unique_ptr<StreamSmoother> OneEuro(const OneEuroOptions& o) {
  return *OneEuroFilter::Create({true, true}, o);
}

std::unique_ptr<StreamSmoother> FixedLagOf(StreamLayout layout, double lag, double cutoff_hz) {
  FixedLagOptions o;
  o.lag_seconds = lag;
  o.smoothing.position_cutoff_hz = o.smoothing.orientation_cutoff_hz = cutoff_hz;
  return *FixedLagSmoother::Create(layout, o);
}

// Microseconds per frame of pushing every frame of m through s, one at a time.
double MicrosecondsPerFrame(StreamSmoother& s, const Motion& m, double* longest) {
  const double t = Now();
  RunAll(s, m, longest);
  return (Now() - t) / m.frames() * 1e6;
}

// The exact fixed-lag estimate's cost by lag: it must stay flat as the lag grows.
void WorkByLag(const Motion& m) {
  std::printf("exact fixed-lag estimate, us per frame by lag (1 kHz, %zu frames, one thread)\n",
              m.frames());
  std::printf("%-8s %-8s %12s %12s %12s %16s\n", "lag ms", "cutoff", "both", "positions",
              "orientations", "longest push ms");
  for (double cutoff : {6.0, 2.0}) {
    for (double lag : {0.01, 0.03, 0.05, 0.1, 0.2, 0.5}) {
      double longest = 0;
      const double both = MicrosecondsPerFrame(*FixedLagOf({true, true}, lag, cutoff), m, &longest);
      const double p = MicrosecondsPerFrame(*FixedLagOf({true, false}, lag, cutoff), m, nullptr);
      const double q = MicrosecondsPerFrame(*FixedLagOf({false, true}, lag, cutoff), m, nullptr);
      std::printf("%-8.0f %-5.0f Hz %12.2f %12.2f %12.2f %16.3f\n", lag * 1e3, cutoff, both, p, q,
                  longest * 1e3);
    }
  }
}

void PerFrameWork() {
  WorkByLag(Synthetic(20000, 1000, 1));
  std::printf("\nper-frame work, 1 kHz head-like motion with noise (one thread)\n");
  std::printf("%-30s %10s %14s %14s\n", "method", "frames", "us per frame", "longest push ms");
  auto row = [](const char* name, StreamSmoother& s, const Motion& m) {
    double longest = 0;
    const double us = MicrosecondsPerFrame(s, m, &longest);
    std::printf("%-30s %10zu %14.2f %14.3f\n", name, m.frames(), us, longest * 1e3);
    return longest;
  };
  for (size_t n : {10000, 100000}) {
    const Motion m = Synthetic(n, 1000, 1);
    for (double lag : {0.01, 0.1}) {
      char name[64];
      std::snprintf(name, sizeof name, "fixed-lag %.0f ms", lag * 1e3);
      row(name, *FixedLag(lag), m);
    }
    const double longest = row("fixed-lag 30 ms, automatic", *AutomaticFixedLag(0.03), m);
    if (n == 10000) {
      // What one choice of the weights costs: the batch automatic solve of its 2000 frames. A
      // choice on the pushing thread would make the longest push at least this.
      SmoothingOptions o;
      o.automatic = true;
      o.robust_loss = RobustLoss::kNone;
      const size_t k = kLiveTuneHistoryFrames;
      std::vector<double> p(3 * k), q(4 * k);
      const double t = Now();
      if (!SmoothTrack(TrackView{absl::MakeConstSpan(m.time).first(k),
                                 absl::MakeConstSpan(m.position).first(3 * k),
                                 absl::MakeConstSpan(m.orientation).first(4 * k), {}, {}},
                       o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)})
               .ok()) {
        std::abort();
      }
      const double choice = Now() - t;
      std::printf("  one choice of the weights (batch solve of %zu frames): %.3f ms; the longest "
                  "automatic push is %.2f of it (it runs in the background)\n",
                  k, choice * 1e3, longest / choice);
    }
    auto s = OneEuro(OneEuroOptions());
    row("one-euro", *s, m);
  }
}

struct Errors {
  double position, angle;
};

// RMSE over frames [from, end).
Errors ErrorTo(const std::vector<StreamFrame>& out, const Motion& clean, size_t from = 0) {
  double p = 0, a = 0;
  for (size_t k = from; k < out.size(); ++k) {
    p += (Vec3(out[k].position.data()) - Vec3(&clean.position[3 * k])).squaredNorm();
    const double d = AngleBetween(LoadQuat(out[k].orientation.data()), LoadQuat(&clean.orientation[4 * k]));
    a += d * d;
  }
  const double n = static_cast<double>(out.size() - from);
  return {std::sqrt(p / n), std::sqrt(a / n)};
}

// `m` with seeded Gaussian noise: sigma_m per position axis, sigma_deg per rotation axis.
Motion WithNoise(const Motion& m, double sigma_m, double sigma_deg) {
  Motion noisy = m;
  testing::AddFrameNoise(noisy.position, noisy.orientation, sigma_m, sigma_deg / kDeg);
  return noisy;
}

std::unique_ptr<StreamSmoother> StreamWith(double lag, const SmoothingOptions& smoothing) {
  FixedLagOptions o;
  o.lag_seconds = lag;
  o.smoothing = smoothing;
  return *FixedLagSmoother::Create({true, true}, o);
}

// The GCV weights a batch request in automatic mode (least squares) chooses on the whole motion.
std::pair<double, double> BatchGcvWeights(const Motion& m) {
  SmoothingOptions o;
  o.automatic = true;
  o.robust_loss = RobustLoss::kNone;
  std::vector<double> p(m.position.size()), q(m.orientation.size());
  absl::StatusOr<TrackSummary> s = SmoothTrack(TrackView{m.time, m.position, m.orientation, {}, {}},
                                               o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)});
  if (!s.ok()) std::abort();
  return {s->position.smoothing_weight, s->orientation.smoothing_weight};
}

// Frames [begin, end) of m.
Motion Slice(const Motion& m, size_t begin, size_t end) {
  Motion s;
  s.time.assign(m.time.begin() + begin, m.time.begin() + end);
  s.position.assign(m.position.begin() + 3 * begin, m.position.begin() + 3 * end);
  s.orientation.assign(m.orientation.begin() + 4 * begin, m.orientation.begin() + 4 * end);
  return s;
}

// The live issue's quality table for one motion (+ 2 mm / 0.5 deg noise): by lag, RMSE mm / deg
// of the exact fixed-lag estimate at the lag-aware strength (least squares, to compare
// strengths alone), at the best fixed cutoff for that lag (an oracle: a grid of 2^(1/4) steps
// from 0.5 to 16 Hz, best per curve), at the batch GCV weights, and of the 1-euro filter.
void LagTable(const std::string& name, const Motion& clean) {
  const Motion noisy = WithNoise(clean, 0.002, 0.5);
  const auto [alpha, beta] = BatchGcvWeights(noisy);
  // Scored once the first choice is in effect (by 3.25 s, the latest offset): before it every
  // stream has 6 Hz.
  size_t from = 0;
  while (from < clean.frames() &&
         clean.time[from] - clean.time[0] <
             kLiveTuneFirstSeconds + kLiveTuneSpreadSeconds + kLiveTuneApplySeconds) {
    ++from;
  }
  std::printf("\nlag-aware strength: %s (%zu frames, scored from frame %zu), RMSE mm / deg to "
              "the clean motion\n",
              name.c_str(), clean.frames(), from);
  std::printf("%-7s %16s %16s %18s %16s %16s %13s\n", "lag ms", "lag-aware", "oracle cutoff",
              "oracle Hz (p / q)", "batch GCV wt", "1-euro", "aware/oracle");
  const Errors euro = ErrorTo(RunAll(*OneEuro(OneEuroOptions()), noisy), clean, from);
  for (double lag : {0.03, 0.05, 0.1, 0.2}) {
    SmoothingOptions aware;
    aware.robust_loss = RobustLoss::kNone;
    const Errors a = ErrorTo(RunAll(*StreamWith(lag, aware), noisy), clean, from);
    Errors oracle{1e9, 1e9};
    double best_p = 0, best_q = 0;
    for (int i = 0; i <= 20; ++i) {
      SmoothingOptions o;
      o.position_cutoff_hz = o.orientation_cutoff_hz = 0.5 * std::pow(2.0, i / 4.0);
      if (*o.position_cutoff_hz * 2 * (clean.time[1] - clean.time[0]) >= 0.9) break;
      const Errors e = ErrorTo(RunAll(*StreamWith(lag, o), noisy), clean, from);
      if (e.position < oracle.position) oracle.position = e.position, best_p = *o.position_cutoff_hz;
      if (e.angle < oracle.angle) oracle.angle = e.angle, best_q = *o.orientation_cutoff_hz;
    }
    SmoothingOptions gcv;
    gcv.alpha = alpha;
    gcv.beta = beta;
    const Errors g = ErrorTo(RunAll(*StreamWith(lag, gcv), noisy), clean, from);
    std::printf("%-7.0f %7.3f / %6.3f %7.3f / %6.3f %8.2f / %7.2f %7.3f / %6.3f %7.3f / %6.3f %6.3f / %5.3f\n",
                lag * 1e3, a.position * 1e3, a.angle * kDeg, oracle.position * 1e3,
                oracle.angle * kDeg, best_p, best_q, g.position * 1e3, g.angle * kDeg,
                euro.position * 1e3, euro.angle * kDeg, a.position / oracle.position,
                a.angle / oracle.angle);
  }
  // 1% glitch frames (5 cm / 20 deg) at 0.1 s: the robust stream against the plain one.
  Motion glitched = noisy;
  testing::AddGlitches(glitched.position, glitched.orientation);
  SmoothingOptions plain, robust;
  plain.robust_loss = RobustLoss::kNone;
  const Errors e_plain = ErrorTo(RunAll(*StreamWith(0.1, plain), glitched), clean);
  const Errors e_robust = ErrorTo(RunAll(*StreamWith(0.1, robust), glitched), clean);
  std::printf("  1%% glitches (5 cm / 20 deg), 0.1 s lag: plain %.3f / %.3f, robust (default) "
              "%.3f / %.3f: %.2fx / %.2fx\n",
              e_plain.position * 1e3, e_plain.angle * kDeg, e_robust.position * 1e3,
              e_robust.angle * kDeg, e_robust.position / e_plain.position,
              e_robust.angle / e_plain.angle);
}

void LagTables(const std::string& bundled) {
  absl::StatusOr<TrajectoryFile> f = ReadTrajectoryFile(bundled);
  if (f.ok()) LagTable(bundled, Motion{f->time, f->position, f->orientation});
  const std::string desk = POSEFAIR_SOURCE_DIR "/../shared/data/fr2_desk_groundtruth.txt";
  absl::StatusOr<TrajectoryFile> d = ReadTrajectoryFile(desk);
  if (d.ok()) {
    const Motion all{d->time, d->position, d->orientation};
    LagTable(desk + " (first 6000 frames)", Slice(all, 0, std::min<size_t>(6000, all.frames())));
  } else {
    std::printf("\n%s not readable, skipped\n", desk.c_str());
  }
  LagTable("synthetic head-like motion, 100 Hz", Synthetic(3000, 100, 7, 0));
}

void Quality(const std::string& path) {
  absl::StatusOr<TrajectoryFile> file = ReadTrajectoryFile(path);
  if (!file.ok()) {
    std::printf("\nquality: %s not readable, skipped\n", path.c_str());
    return;
  }
  Motion clean{file->time, file->position, file->orientation};
  const Motion noisy = WithNoise(clean, 0.002, 0.5);
  std::vector<StreamFrame> raw;
  for (size_t k = 0; k < noisy.frames(); ++k) raw.push_back(noisy.Frame(k));
  std::printf("\nquality: %s (%zu frames) + 2 mm / 0.5 deg noise, RMSE to the clean file\n",
              path.c_str(), clean.frames());
  std::printf("%-44s %9s %9s\n", "method", "mm", "deg");
  auto row = [](const char* name, Errors e) {
    std::printf("%-44s %9.3f %9.3f\n", name, e.position * 1e3, e.angle * kDeg);
  };
  row("input (noisy)", ErrorTo(raw, clean));
  // Batch at the 6 Hz cutoff the live smoothers use, via the same frames (the batch default
  // mode chooses its own strength; the live ones are compared at equal weights).
  const Errors b = ErrorTo(BatchAt(noisy, kDefaultCutoffHz), clean);
  row("batch (6 Hz cutoff, the live default)", b);
  for (double lag : {0.03, 0.05, 0.1, 0.2}) {
    auto s = FixedLag(lag);
    const Errors e = ErrorTo(RunAll(*s, noisy), clean);
    char name[80];
    std::snprintf(name, sizeof name, "fixed-lag %.0f ms (%.1f%% / %.1f%% over batch)", lag * 1e3,
                  100 * (e.position / b.position - 1), 100 * (e.angle / b.angle - 1));
    row(name, e);
  }
  row("fixed-lag 100 ms, automatic strength", ErrorTo(RunAll(*AutomaticFixedLag(0.1), noisy), clean));
  {  // Heavier noise, where the 6 Hz default is too weak.
    const Motion heavy = WithNoise(clean, 0.008, 2);
    const Errors six = ErrorTo(RunAll(*FixedLag(0.1), heavy), clean);
    const Errors chosen = ErrorTo(RunAll(*AutomaticFixedLag(0.1), heavy), clean);
    const Errors batch = ErrorTo(BatchAt(heavy, 0), clean);
    std::printf("  with 8 mm / 2 deg noise instead: 6 Hz %.3f / %.3f, automatic %.3f / %.3f, "
                "batch default mode %.3f / %.3f\n",
                six.position * 1e3, six.angle * kDeg, chosen.position * 1e3, chosen.angle * kDeg,
                batch.position * 1e3, batch.angle * kDeg);
  }
  // The lag a cutoff needs: a stiff weight looks further ahead than a short lag shows it, and
  // the emitted frames, held fixed, pass the error on. Batch at the same cutoff for reference.
  std::printf("fixed-lag RMSE mm / deg by cutoff (rows) and lag (columns); batch alike\n");
  std::printf("%-10s", "cutoff");
  const double lags[] = {0.03, 0.05, 0.1, 0.2, 0.4};
  for (double lag : lags) std::printf(" %8.0f ms    ", lag * 1e3);
  std::printf("  batch\n");
  for (double cutoff : {1.5, 2.0, 3.0, 4.0, 6.0, 9.0}) {
    std::printf("%5.1f Hz   ", cutoff);
    for (double lag : lags) {
      const Errors e = ErrorTo(RunAll(*FixedLag(lag, cutoff), noisy), clean);
      std::printf(" %7.2f / %5.3f", e.position * 1e3, e.angle * kDeg);
    }
    const Errors e = ErrorTo(BatchAt(noisy, cutoff), clean);
    std::printf("  %5.2f / %5.3f\n", e.position * 1e3, e.angle * kDeg);
  }
  row("one-euro, defaults", ErrorTo(RunAll(*OneEuro(OneEuroOptions()), noisy), clean));
  // Best-tuned 1-euro: a grid over its three parameters, best per curve (tuned on the clean
  // file, so an upper bound on what tuning can reach).
  Errors best{1e9, 1e9};
  OneEuroOptions best_p, best_q;
  for (double mc : {0.25, 0.5, 1.0, 2.0, 4.0}) {
    for (double beta : {2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0}) {
      for (double dc : {1.0, 3.0, 10.0}) {
        OneEuroOptions o;
        o.min_cutoff_hz = mc;
        o.speed_coefficient = o.orientation_speed_coefficient = beta;
        o.derivative_cutoff_hz = dc;
        const Errors e = ErrorTo(RunAll(*OneEuro(o), noisy), clean);
        if (e.position < best.position) best.position = e.position, best_p = o;
        if (e.angle < best.angle) best.angle = e.angle, best_q = o;
      }
    }
  }
  row("one-euro, best of a 120-point grid per curve", best);
  std::printf("  best position: min cutoff %.2f Hz, speed %.0f Hz/(m/s), derivative %.0f Hz\n",
              best_p.min_cutoff_hz, best_p.speed_coefficient, best_p.derivative_cutoff_hz);
  std::printf("  best orientation: min cutoff %.2f Hz, speed %.0f Hz/(rad/s), derivative %.0f Hz\n",
              best_q.min_cutoff_hz, best_q.orientation_speed_coefficient,
              best_q.derivative_cutoff_hz);
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

// The machine's own wakeup delays while a run goes on: a thread that sleeps 1 ms at a time
// counts the wakeups more than 1 ms late, and the latest. A stall it sees holds up every stream
// at once, whatever the server does.
class WakeupWatch {
 public:
  WakeupWatch()
      : thread_([this] {
          while (!done_) {
            const double before = Now();
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
            const double late = Now() - before - 1e-3;
            if (late > 1e-3) ++late_;
            worst_ = std::max(worst_, late);
          }
        }) {}
  // Stops the watch; the counts are final after it.
  void Stop() {
    done_ = true;
    thread_.join();
  }
  int late() const { return late_; }
  double worst() const { return worst_; }

 private:
  std::atomic<bool> done_{false};
  int late_ = 0;
  double worst_ = 0;
  std::thread thread_;
};

// 16 streams at 1000 frames/s each, `per_message` frames per message, over loopback to a server
// in this process. Server-added time: receive to send (the stats' handling_seconds of the
// response that carried the frame). Beyond-lag: a frame back minus the sending of the message
// whose frame made it due (the one `lag` later), so the configured lag itself is not counted.
// With `batch_frames`, batch Smooth calls of that many frames (6 Hz named) run on the same
// server meanwhile, one every 0.25 s: a capture's takes smoothed beside its live streams.
void Latency(const char* label, const v1::StreamConfig& config, double lag, int per_message,
             double seconds, size_t batch_frames = 0) {
  WorkerPool pool(1);
  MotionSmootherService service(pool, ServiceLimits());
  service.set_log_calls(false);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                     grpc::InsecureChannelCredentials());
  static const int kStreams =
      std::getenv("BENCH_STREAMS") ? std::atoi(std::getenv("BENCH_STREAMS")) : 16;
  constexpr double kRate = 1000;
  const size_t frames = static_cast<size_t>(seconds * kRate);
  const size_t lag_frames = static_cast<size_t>(std::lround(lag * kRate));
  std::vector<std::vector<double>> handling(kStreams), beyond(kStreams);
  std::vector<std::thread> clients;
  std::atomic<int> failures{0};
  const double start = Now() + 0.2;
  WakeupWatch watch;
  for (int c = 0; c < kStreams; ++c) {
    clients.emplace_back([&, c] {
      // Devices are not synchronised: each stream's frames come at its own phase.
      const double phase = c / (kStreams * kRate);
      const Motion m = Synthetic(frames, kRate, 100 + c);
      auto stub = v1::MotionSmoother::NewStub(channel);
      std::vector<double> sent_at(frames, 0);
      std::mutex mu;
      size_t back = 0;
      auto stream = LiveStream::Open(*stub, config, [&](const v1::StreamResponse& r) {
        const double now = Now();
        std::lock_guard<std::mutex> lock(mu);
        for (const v1::Track& t : r.frames()) {
          for (int k = 0; k < t.time_size(); ++k, ++back) {
            if (back + lag_frames < frames && sent_at[back + lag_frames] > 0) {
              beyond[c].push_back(now - sent_at[back + lag_frames]);
              handling[c].push_back(r.stats().handling_seconds());
            }
          }
        }
      });
      if (!stream.ok()) {
        ++failures;
        return;
      }
      for (size_t k = 0; k < frames; k += per_message) {
        const size_t end = std::min(frames, k + per_message);
        // A message goes when its last frame has been measured.
        std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(start + phase + m.time[end - 1]))));
        v1::StreamRequest request;
        v1::Track* t = request.add_frames();
        t->set_name("device");
        for (size_t i = k; i < end; ++i) {
          t->add_time(m.time[i]);
          t->mutable_position()->Add(&m.position[3 * i], &m.position[3 * i + 3]);
          t->mutable_orientation()->Add(&m.orientation[4 * i], &m.orientation[4 * i + 4]);
        }
        {
          std::lock_guard<std::mutex> lock(mu);
          const double now = Now();
          for (size_t i = k; i < end; ++i) sent_at[i] = now;
        }
        if (!(*stream)->Send(request)) break;
      }
      if (!(*stream)->Finish().ok()) ++failures;
    });
  }
  std::atomic<bool> streaming{true};
  std::atomic<int> batch_calls{0};
  std::thread batch;
  if (batch_frames > 0) {
    batch = std::thread([&] {
      const Motion m = Synthetic(batch_frames, kRate, 7);
      v1::SmoothRequest request;
      v1::Track* t = request.add_tracks();
      t->set_name("take");
      t->mutable_time()->Add(m.time.begin(), m.time.end());
      t->mutable_position()->Add(m.position.begin(), m.position.end());
      t->mutable_orientation()->Add(m.orientation.begin(), m.orientation.end());
      request.mutable_options()->set_position_cutoff_hz(6);
      request.mutable_options()->set_orientation_cutoff_hz(6);
      auto stub = v1::MotionSmoother::NewStub(channel);
      while (streaming.load()) {
        grpc::ClientContext context;
        v1::SmoothResponse response;
        if (!stub->Smooth(&context, request, &response).ok()) {
          std::fprintf(stderr, "batch call failed\n");
          std::abort();
        }
        ++batch_calls;
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
      }
    });
  }
  for (std::thread& t : clients) t.join();
  streaming.store(false);
  if (batch.joinable()) batch.join();
  watch.Stop();
  server->Shutdown();
  std::vector<double> h, b;
  for (int c = 0; c < kStreams; ++c) {
    h.insert(h.end(), handling[c].begin(), handling[c].end());
    b.insert(b.end(), beyond[c].begin(), beyond[c].end());
  }
  std::printf("%-26s %8zu %10.3f %10.3f %12.3f %12.3f %6d %9d %9.2f", label, h.size(),
              Percentile(h, 0.5) * 1e3, Percentile(h, 0.99) * 1e3, Percentile(b, 0.5) * 1e3,
              Percentile(b, 0.99) * 1e3, failures.load(), watch.late(), watch.worst() * 1e3);
  if (batch_frames > 0) {
    std::printf("   (%d batch calls of %zu frames)", batch_calls.load(), batch_frames);
  }
  std::printf("\n");
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  using namespace posefair;
  RetainFreedHeap(size_t{64} << 20);
  const std::string data = argc > 1 ? argv[1] : POSEFAIR_SOURCE_DIR "/data/freiburg1_xyz-groundtruth.txt";
  if (!std::getenv("BENCH_SKIP_WORK")) PerFrameWork();
  if (!std::getenv("BENCH_SKIP_QUALITY")) Quality(data);
  if (!std::getenv("BENCH_SKIP_LAG_TABLES")) LagTables(data);
  const double seconds = std::getenv("BENCH_STREAM_SECONDS") ? std::atof(std::getenv("BENCH_STREAM_SECONDS")) : 5;
  std::printf("\nlatency: 16 streams x 1000 frames/s over loopback, clients and server on this machine, %.0f s\n",
              seconds);
  {
    // The control: the same watch on this machine with nothing else running.
    WakeupWatch idle;
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    idle.Stop();
    std::printf("idle machine, %.0f s: %d wakeups more than 1 ms late, the latest %.2f ms\n",
                seconds, idle.late(), idle.worst() * 1e3);
  }
  std::printf("%-26s %8s %10s %10s %12s %12s %6s %9s %9s\n", "method", "frames", "server p50",
              "server p99", "beyond-lag p50", "beyond-lag p99", "failed", "late wake", "latest");
  std::printf("%-26s %8s %10s %10s %12s %12s %6s %9s %9s\n", "", "", "ms", "ms", "ms", "ms", "",
              "> 1 ms", "ms");
  // "fixed", "named" (its last line alone) or "euro".
  const std::string only = std::getenv("BENCH_STREAM_ONLY") ? std::getenv("BENCH_STREAM_ONLY") : "";
  v1::StreamConfig fixed;
  if (only.empty() || only == "fixed") {
    for (double lag : {0.01, 0.03, 0.1}) {
      fixed.set_lag_seconds(lag);
      char label[48];
      std::snprintf(label, sizeof label, "fixed-lag %.0f ms", lag * 1e3);
      Latency(label, fixed, lag, 1, seconds);
    }
    Latency("fixed-lag 100 ms, 4/message", fixed, 0.1, 4, seconds);
  }
  if (only.empty() || only == "fixed" || only == "named") {
    v1::StreamConfig named;  // least squares at a named cutoff: no choices, no gate
    named.set_lag_seconds(0.1);
    named.mutable_options()->set_position_cutoff_hz(6);
    named.mutable_options()->set_orientation_cutoff_hz(6);
    Latency("fixed-lag 100 ms, 6 Hz named", named, 0.1, 1, seconds);
  }
  if (only.empty() || only == "batch") {
    v1::StreamConfig named;
    named.set_lag_seconds(0.1);
    named.mutable_options()->set_position_cutoff_hz(6);
    named.mutable_options()->set_orientation_cutoff_hz(6);
    Latency("named, beside batch calls", named, 0.1, 1, seconds, 40000);  // within 4 MiB
  }
  v1::StreamConfig euro;
  euro.set_method(v1::STREAM_METHOD_ONE_EURO);
  if (only.empty() || only == "euro") Latency("one-euro", euro, 0, 1, seconds);
  return 0;
}
