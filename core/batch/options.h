// What a caller can ask of the smoother (the Options half of the Ceres-like pair). Every field
// says its default; ValidateOptions (validation.h) states which combinations are refused.
#ifndef POSEFAIR_CORE_BATCH_OPTIONS_H_
#define POSEFAIR_CORE_BATCH_OPTIONS_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

namespace posefair {

enum class Method {
  // Positions: one banded LDL^T solve of eq. (22). Orientations: Riemannian Gauss-Newton with
  // Levenberg-Marquardt damping on eq. (23), O(n) per iteration.
  kExact,
  // The paper's gradient descent, eq. (24-25), with Armijo backtracking so every accepted step
  // provably lowers the objective. Slow; kept as the reference the tests compare against.
  kGradientDescent,
};

enum class RobustLoss {
  // Plain least squares: the paper's D.
  kNone,
  // rho(r) = r^2 for r <= c, 2 c r - c^2 beyond: convex, so the solve stays unique; a glitch
  // pulls with the force of a residual of length c, whatever its size.
  kHuber,
  // rho(r) = c^2 log(1 + r^2 / c^2): redescending, a glitch's pull fades as it grows. Not
  // convex; the fit starts from the Huber solution, which is why it lands in the right basin.
  kCauchy,
};

enum class OutputSign {
  // q*_0 has w >= 0 and every next quaternion lies in the hemisphere of the previous one.
  kContinuous,
  // Each output quaternion takes the sign of its input quaternion (of the previous output
  // where the input is missing), for pipelines that keyed on the input's signs.
  kMatchInput,
};

// The start of the automatic choice, and the weight of live streams that name neither a weight
// nor a cutoff: 6 Hz, the classic cutoff for human motion capture (Winter), lowered to a
// quarter of the sampling rate for slow trackers.
inline constexpr double kDefaultCutoffHz = 6.0;

// Below this many instants (or observed frames) a curve has too few residuals for GCV or a
// noise scale: it gets the default cutoff's weight and, unless asked, plain least squares
// (short pieces between tracking losses, mostly); a live choice waits for more frames.
inline constexpr int64_t kMinAutomaticInstants = 10;

// In the default mode a track is split where no observed frame comes for longer than
// max(kDefaultMaxGapSeconds, kDefaultMaxGapSteps x the track's median step): a tracking loss is
// long against the track's own rhythm, so a 1 Hz track or irregular keyframes stay whole while a
// 100 Hz capture still splits at a loss of a second (see max_gap_seconds).
inline constexpr double kDefaultMaxGapSeconds = 1.0;
inline constexpr double kDefaultMaxGapSteps = 10.0;

struct SmoothingOptions {
  // Weight of the position strain energy in eq. (22), in s^4 (E is built from divided
  // differences in m/s^2, so alpha/h^4 is the dimensionless strength). >= 0; 0 returns the
  // input. Unset: derived from position_cutoff_hz. Setting both is an error.
  std::optional<double> alpha;
  // Weight of the angular-acceleration energy in eq. (23), in s^4, as alpha. >= 0.
  std::optional<double> beta;
  // Cutoff in Hz where the interior position filter has gain 1/2 (docs/method.md mapping); must be
  // > 0 and below the Nyquist frequency of the median step. Unset and alpha unset:
  // kDefaultCutoffHz (or a quarter of the sampling rate, whichever is lower).
  std::optional<double> position_cutoff_hz;
  // The same for orientations and beta.
  std::optional<double> orientation_cutoff_hz;

  // Choose alpha and beta from the data alone by generalised cross-validation (GCV; for
  // orientations on eq. (23) linearised at the current iterate). A curve whose weight and
  // cutoff are both unset is automatic anyway; true with a weight or cutoff set is an error.
  bool automatic = false;
  // Robust distance terms (Huber or Cauchy by IRLS, scale from the residuals' median). Unset:
  // Huber for automatic curves, none (the paper's least squares) for a curve whose weight or
  // cutoff is named, so the paper's objective stays reproducible exactly.
  std::optional<RobustLoss> robust_loss;
  // The track is split where no frame of positive weight comes for longer than this (s, > 0),
  // and each piece is smoothed on its own: the energy never bridges a tracking loss. Frames
  // inside such a gap take the value of the nearer piece's end. Shorter gaps are filled.
  // Unset: the default-mode rule above (kDefaultMaxGapSeconds, or kDefaultMaxGapSteps median
  // steps if longer) when the options name no weight and no cutoff, never otherwise. Streams
  // split the same way (fixed_lag_smoother.h).
  std::optional<double> max_gap_seconds;

  // The finest step the input's values were written with: positions in m, orientations in rad
  // (a quaternion printed to 10^-d per component resolves about 2 x 10^-d rad). The robust
  // loss's noise scale is never taken below one such step, so a clean file's rounding is not
  // read as noise with outliers: no frame within 5.6 steps of the fit (Huber) is an outlier.
  // >= 0 and finite; unset or 0: no floor. Batch only (it bounds the robust loss).
  std::optional<double> position_resolution;
  std::optional<double> orientation_resolution;

  // Solver for both curves. Default: kExact.
  Method method = Method::kExact;
  // Iterative solvers stop when |grad G| <= tolerance * |grad G at the start| (the start is the
  // input, gaps filled); the exact orientation solver also when its next step would turn no
  // instant by more than max(1e-8, 1000 tolerance) rad (method.md, Termination). Must be >= 0;
  // 0 means the default, 1e-10.
  double tolerance = 0;
  // Upper bound on iterations per curve, so a call always terminates. Must be >= 0; 0 means the
  // method's default: 100 for kExact, 20000 for kGradientDescent. Reaching it leaves
  // converged = false in the summary.
  int max_iterations = 0;
  // Sign convention of the output quaternions. Default: kContinuous.
  OutputSign output_sign = OutputSign::kContinuous;

  // Polled between iterations; returning true abandons the solve with CANCELLED. Lets a server
  // stop work for a cancelled or expired call. Default: never. Must be safe to call from two
  // threads at once when run_jobs is set.
  std::function<bool()> cancelled;

  // Runs independent jobs, possibly at once, and returns when all are done (a thread pool's
  // RunAll; the caller's threads bound the parallelism, the core starts none). SmoothTrack hands
  // it the pieces of a track split at tracking losses (the longest first), and a piece's two
  // curves when both are adaptive (kParallelCurveFrames), whose costs are then alike (the
  // orientations first), a long GCV search's grid in two halves, and a long orientation solve's
  // first sweep beside a job that faults its fresh factor in (kPrefaultInstants). Jobs it runs
  // may hand it jobs of their own. Default (empty): one after another on the calling thread.
  // The output is the same either way, bit for bit.
  std::function<void(std::vector<std::function<void()>>)> run_jobs;
};

// Whether the options name a weight or a cutoff for either curve; the default mode is neither.
inline bool NamesAWeight(const SmoothingOptions& o) {
  return o.alpha || o.beta || o.position_cutoff_hz || o.orientation_cutoff_hz;
}

// A piece of at least this many frames has its curves fitted through run_jobs when both are
// adaptive (automatic or robust). Such a piece takes ~4 ms or more in the default mode, against
// a pool's hand-over of tens of microseconds. The fidelity bench's real files, at 788, 3000 and
// 20957 frames, took 17-20% less time. A plain position solve is ~5% of the orientations' and
// stays on the calling thread, so a named solve's peak memory is not raised by running the two
// at once.
inline constexpr int64_t kParallelCurveFrames = 512;

inline constexpr double kDefaultTolerance = 1e-10;
inline constexpr int kDefaultExactIterations = 100;
inline constexpr int kDefaultGradientDescentIterations = 20000;

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_OPTIONS_H_
