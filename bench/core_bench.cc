// posefair_core_bench: ns/frame and peak extra memory of the exact solvers for n = 1e3..1e6 at
// weak and strong smoothing, and their speed-up over the paper's gradient descent run to the
// same objective, all measured in one run so the ratios are robust to a noisy machine.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "core/batch/internal/gradient_descent.h"
#include "core/batch/internal/initial_guess.h"
#include "core/batch/internal/position_fairing.h"
#include "core/numerics/quaternion.h"
#include "core/batch/smoother.h"
#include "core/numerics/internal/timeline.h"
#include "server/worker_pool.h"

// Peak heap use beyond a baseline: every allocation goes through these.
namespace {
std::atomic<size_t> g_current{0};
std::atomic<size_t> g_peak{0};
}  // namespace

namespace {
// Each block carries its size and base in a header of `align` bytes (>= 16) before the user
// pointer, so plain and aligned allocations are counted alike.
void* CountedAlloc(size_t size, size_t align) {
  align = align < 16 ? 16 : align;
  void* base = std::aligned_alloc(align, (size + 2 * align - 1) / align * align);
  if (base == nullptr) throw std::bad_alloc();
  char* user = static_cast<char*>(base) + align;
  reinterpret_cast<size_t*>(user)[-1] = size;
  reinterpret_cast<void**>(user)[-2] = base;
  const size_t now = g_current.fetch_add(size) + size;
  size_t peak = g_peak.load();
  while (now > peak && !g_peak.compare_exchange_weak(peak, now)) {
  }
  return user;
}
void CountedFree(void* p) {
  if (p == nullptr) return;
  g_current.fetch_sub(reinterpret_cast<size_t*>(p)[-1]);
  std::free(reinterpret_cast<void**>(p)[-2]);
}
}  // namespace

void* operator new(size_t size) { return CountedAlloc(size, 16); }
void* operator new(size_t size, std::align_val_t a) {
  return CountedAlloc(size, static_cast<size_t>(a));
}
void operator delete(void* p) noexcept { CountedFree(p); }
void operator delete(void* p, size_t) noexcept { CountedFree(p); }
void operator delete(void* p, std::align_val_t) noexcept { CountedFree(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { CountedFree(p); }

namespace posefair {
namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct Track {
  std::vector<double> time, position, orientation;
};

// 1 kHz-like synthetic motion with 2 mm / 0.5 degree noise; h = 1 ms, or jittered by up to
// 20% per frame like a real tracker's clock (the general, non-Toeplitz path).
Track MakeTrack(int n, double h, bool jitter = false) {
  Track t;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> wobble(-0.2 * h, 0.2 * h);
  std::normal_distribution<double> pos(0, 0.002), ang(0, 0.5 * 3.14159265358979 / 180);
  t.time.resize(n);
  t.position.resize(3 * n);
  t.orientation.resize(4 * n);
  for (int k = 0; k < n; ++k) {
    const double s = k * h + (jitter ? wobble(rng) : 0.0);
    t.time[k] = s;
    t.position[3 * k] = 0.3 * std::sin(1.1 * s) + pos(rng);
    t.position[3 * k + 1] = 0.2 * std::cos(0.7 * s) + pos(rng);
    t.position[3 * k + 2] = 1.5 + 0.1 * std::sin(2.3 * s) + pos(rng);
    const Quat q = Exp(Vec3(0.8 * std::sin(0.9 * s), 0.5 * std::cos(1.3 * s), 0.6 * s)) *
                   Exp(Vec3(ang(rng), ang(rng), ang(rng)));
    StoreQuat(q, &t.orientation[4 * k]);
  }
  return t;
}

struct Measurement {
  double ns_per_frame = 0;
  double peak_bytes_per_frame = 0;
  TrackSummary summary;
};

// Smooths one curve of `t` (positions or orientations) `reps` times; best time, peak memory.
Measurement Run(const Track& t, bool positions, double weight, int reps) {
  const size_t n = t.time.size();
  std::vector<double> out(positions ? 3 * n : 4 * n);
  TrackView view{t.time, {}, {}, {}, {}};
  TrackOutput o;
  SmoothingOptions options;
  if (positions) {
    view.position = t.position;
    o.position = absl::MakeSpan(out);
    options.alpha = weight;
  } else {
    view.orientation = t.orientation;
    o.orientation = absl::MakeSpan(out);
    options.beta = weight;
  }
  Measurement m;
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const size_t base = g_current.load();
    g_peak.store(base);
    const auto a = std::chrono::steady_clock::now();
    absl::StatusOr<TrackSummary> s = SmoothTrack(view, options, o);
    const auto b = std::chrono::steady_clock::now();
    if (!s.ok()) {
      std::fprintf(stderr, "smooth failed: %s\n", s.status().ToString().c_str());
      std::exit(1);
    }
    m.summary = *s;
    best = std::min(best, Seconds(a, b));
    m.peak_bytes_per_frame = static_cast<double>(g_peak.load() - base) / n;
  }
  m.ns_per_frame = best * 1e9 / n;
  return m;
}

// The position solve alone (Timeline + SolvePositionsExact, no validation or diagnostics).
double PositionSolveNsPerFrame(const Track& t, double alpha, int reps) {
  const size_t n = t.time.size();
  std::vector<double> x(3 * n);
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const auto a = std::chrono::steady_clock::now();
    const Timeline tl(t.time);
    const PositionProblem p{&tl, t.position, {}, alpha};
    if (!SolvePositionsExact(p, {}, absl::MakeSpan(x)).ok()) std::exit(1);
    best = std::min(best, Seconds(a, std::chrono::steady_clock::now()));
  }
  return best * 1e9 / n;
}

// The paper's gradient descent from the same start, until it reaches the exact solver's
// objective to within 1e-8 relative (or gives up); returns seconds, and whether it got there.
std::pair<double, bool> RunDescent(const Track& t, bool positions, double weight,
                                   double target, int max_iterations) {
  const Timeline tl(t.time);
  SolverControl control;
  control.tolerance = 0;
  control.max_iterations = max_iterations;
  control.target_objective = target * (1 + 1e-8);
  const auto a = std::chrono::steady_clock::now();
  bool reached = false;
  if (positions) {
    const PositionProblem p{&tl, t.position, {}, weight};
    std::vector<double> x(3 * tl.size());
    InitialPositions(p, absl::MakeSpan(x));
    absl::StatusOr<SolverReport> r = DescendPositions(p, {}, control, absl::MakeSpan(x));
    reached = r.ok() && r->end.objective <= control.target_objective;
  } else {
    const OrientationProblem p{&tl, t.orientation, {}, weight};
    std::vector<double> x(4 * tl.size());
    InitialOrientations(p, absl::MakeSpan(x));
    absl::StatusOr<SolverReport> r = DescendOrientations(p, {}, control, absl::MakeSpan(x));
    reached = r.ok() && r->end.objective <= control.target_objective;
  }
  return {Seconds(a, std::chrono::steady_clock::now()), reached};
}

// Every strength real data has (the big-files issue): alpha/h^4 = beta/h^4 = 1, 1e3, 1e5 and
// 1e7 (1 kHz at ~6 Hz and ~1 Hz cutoffs are ~5e5 and ~1e8), uniform and jittered steps, at
// 1e6 frames, one thread, to the default relative gradient 1e-10. Targets: positions <= 10
// ns/frame of solve, orientations <= 700 ns/frame.
void StrengthTable(int n) {
  const double h = 1e-3, h4 = h * h * h * h;
  std::printf("\nevery strength, %d frames, one thread, relative gradient 1e-10\n", n);
  std::printf("%-12s %-9s %8s %12s %10s %6s %10s %s\n", "curve", "steps", "kappa", "ns/frame",
              "solve", "iters", "converged", "target");
  for (bool jitter : {false, true}) {
    const Track t = MakeTrack(n, h, jitter);
    for (bool positions : {true, false}) {
      for (double kappa : {1.0, 1e3, 1e5, 1e7}) {
        const Measurement m = Run(t, positions, kappa * h4, 2);
        const CurveSummary& c = positions ? m.summary.position : m.summary.orientation;
        const double solve = positions ? PositionSolveNsPerFrame(t, kappa * h4, 2) : m.ns_per_frame;
        const bool met = positions ? solve <= 10 : solve <= 700;
        char solve_text[32];
        std::snprintf(solve_text, sizeof(solve_text), "%.1f", solve);
        std::printf("%-12s %-9s %8.0e %12.1f %10s %6d %10s %s\n",
                    positions ? "position" : "orientation", jitter ? "jittered" : "uniform", kappa,
                    m.ns_per_frame, positions ? solve_text : "-", c.iterations,
                    c.converged ? "yes" : "no",
                    met ? (positions ? "<= 10: met" : "<= 700: met")
                        : (positions ? "<= 10: NOT met" : "<= 700: NOT met"));
      }
    }
  }
}

// The default mode (GCV strength, Huber loss, gap splitting) against a named 6 Hz cutoff on
// the same track, both curves in one SmoothTrack. Target (the big-files issue): at most 3x. The
// ratio is one thread's; "2 threads" runs the default mode on the service's pool with one worker
// beside the caller (run_jobs: its curves and GCV grids at once), against the same named time.
void DefaultModeTable(const std::vector<int>& sizes) {
  std::printf("\nthe default mode against a named 6 Hz cutoff, both curves\n");
  std::printf("%9s %14s %14s %8s %-15s %14s %8s\n", "frames", "named ns/frame", "default ns/fr",
              "ratio", "target", "2 threads ns/fr", "ratio");
  for (int n : sizes) {
    const Track t = MakeTrack(n, 1e-3);
    std::vector<double> p(3 * n), q(4 * n);
    const TrackView view{t.time, t.position, t.orientation, {}, {}};
    const TrackOutput out{absl::MakeSpan(p), absl::MakeSpan(q)};
    auto best = [&](const SmoothingOptions& options) {
      double seconds = 1e300;
      for (int r = 0; r < 2; ++r) {
        const auto a = std::chrono::steady_clock::now();
        if (!SmoothTrack(view, options, out).ok()) std::exit(1);
        seconds = std::min(seconds, Seconds(a, std::chrono::steady_clock::now()));
      }
      return seconds * 1e9 / n;
    };
    SmoothingOptions named;
    named.position_cutoff_hz = 6;
    named.orientation_cutoff_hz = 6;
    WorkerPool pool(1);
    SmoothingOptions two;
    two.run_jobs = [&pool](std::vector<std::function<void()>> jobs) {
      pool.RunAll(std::move(jobs));
    };
    const double a = best(named), b = best(SmoothingOptions()), c = best(two);
    std::printf("%9d %14.1f %14.1f %7.2fx %-15s %14.1f %7.2fx\n", n, a, b, b / a,
                b <= 3 * a ? "<= 3x: met" : "<= 3x: NOT met", c, c / a);
  }
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  using namespace posefair;
  const bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  if (argc > 1 && std::string(argv[1]) == "--strengths") {
    StrengthTable(1000000);
    DefaultModeTable({100000, 1000000});
    return 0;
  }
  const double h = 1e-3;
  const double h4 = h * h * h * h;
  std::printf("posefair core benchmark: one thread, h = 1 ms, 2 mm / 0.5 deg noise\n");
  std::printf("smoothing: weak = alpha/h^4 = beta/h^4 = 1, strong = 1e3\n\n");
  std::printf("ns/frame: SmoothTrack (validation, solve, diagnostics); solve: the solver alone\n");
  std::printf("%-12s %-7s %9s %12s %10s %14s %6s %10s\n", "curve", "smooth", "frames", "ns/frame",
              "solve", "peak B/frame", "iters", "converged");
  const std::vector<int> sizes = quick ? std::vector<int>{1000, 100000}
                                       : std::vector<int>{1000, 10000, 100000, 1000000};
  for (bool positions : {true, false}) {
    for (double kappa : {1.0, 1e3}) {
      for (int n : sizes) {
        const Track t = MakeTrack(n, h);
        const int reps = n >= 1000000 ? 3 : n >= 100000 ? 5 : 20;
        const Measurement m = Run(t, positions, kappa * h4, reps);
        const CurveSummary& c = positions ? m.summary.position : m.summary.orientation;
        char solve[32] = "-";
        if (positions) {
          std::snprintf(solve, sizeof(solve), "%.1f", PositionSolveNsPerFrame(t, kappa * h4, reps));
        }
        std::printf("%-12s %-7s %9d %12.1f %10s %14.1f %6d %10s\n",
                    positions ? "position" : "orientation", kappa > 1 ? "strong" : "weak", n,
                    m.ns_per_frame, solve, m.peak_bytes_per_frame, c.iterations,
                    c.converged ? "yes" : "no");
      }
    }
  }

  std::printf("\njittered steps (the general path), strong smoothing\n");
  for (bool positions : {true, false}) {
    const int n = quick ? 100000 : 1000000;
    const Track t = MakeTrack(n, h, true);
    const Measurement m = Run(t, positions, 1e3 * h4, 3);
    const CurveSummary& c = positions ? m.summary.position : m.summary.orientation;
    char solve[32] = "-";
    if (positions) std::snprintf(solve, sizeof(solve), "%.1f", PositionSolveNsPerFrame(t, 1e3 * h4, 3));
    std::printf("%-12s %-7s %9d %12.1f %10s %14.1f %6d %10s\n",
                positions ? "position" : "orientation", "strong", n, m.ns_per_frame, solve,
                m.peak_bytes_per_frame, c.iterations, c.converged ? "yes" : "no");
  }

  std::printf("\nspeed-up over the paper's gradient descent, run to the same objective "
              "(1e-8 relative)\n");
  std::printf("%-12s %-7s %9s %12s %12s %10s\n", "curve", "smooth", "frames", "exact ms", "GD ms",
              "speed-up");
  for (bool positions : {true, false}) {
    for (double kappa : {1.0, 1e3}) {
      const int n = 1000;
      const Track t = MakeTrack(n, h);
      const Measurement m = Run(t, positions, kappa * h4, 20);
      const CurveSummary& c = positions ? m.summary.position : m.summary.orientation;
      const auto [gd_seconds, reached] =
          RunDescent(t, positions, kappa * h4, c.objective, quick ? 20000 : 2000000);
      const double exact_ms = m.ns_per_frame * n * 1e-6;
      std::printf("%-12s %-7s %9d %12.3f %12.1f %9.0fx%s\n", positions ? "position" : "orientation",
                  kappa > 1 ? "strong" : "weak", n, exact_ms, gd_seconds * 1e3,
                  gd_seconds * 1e3 / exact_ms, reached ? "" : " (GD did not reach it: a lower bound)");
    }
  }
  StrengthTable(quick ? 100000 : 1000000);
  DefaultModeTable(quick ? std::vector<int>{100000} : std::vector<int>{100000, 1000000});
  return 0;
}
