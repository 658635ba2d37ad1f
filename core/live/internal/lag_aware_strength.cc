// Each trial replays the frames through a recursion, emitting every instant once the newest is
// a lag later (the smoother's rule), and scores its emitted values against the batch output.
#include "core/live/internal/lag_aware_strength.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "core/live/internal/position_recursion.h"
#include "core/live/stream_smoother.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/quaternion.h"

namespace posefair {
namespace {

// A trial polls `cancelled` every this many frames.
constexpr size_t kPollFrames = 256;

// Squared distance between an estimate and the batch output at a frame.
double PositionError(const double* x, const double* target) {
  double e = 0;
  for (int d = 0; d < 3; ++d) e += (x[d] - target[d]) * (x[d] - target[d]);
  return e;
}

// Mean squared error against the batch output of the fixed-lag estimate at weight alpha.
double FixedLagError(double alpha, const LagAwareFrames& f, double lag,
                     const std::function<bool()>& cancelled) {
  PositionRecursion recursion(alpha);
  const size_t n = f.time.size();
  std::vector<size_t> instant_frame;  // first frame of each instant
  size_t emitted = 0;
  const size_t skip = static_cast<size_t>(kLagAwareSkip * n);
  double sum = 0;
  size_t count = 0;
  double x[3];
  auto emit = [&](size_t j) {
    const size_t frame = instant_frame[j];
    if (frame < skip || !(f.weight[frame] > 0)) return;
    if (!recursion.Solve(static_cast<int64_t>(j), absl::MakeSpan(x, 3))) return;
    sum += PositionError(x, &f.batch_output[3 * frame]);
    ++count;
  };
  for (size_t k = 0; k < n; ++k) {
    if (k % kPollFrames == 0 && cancelled && cancelled()) {
      return std::numeric_limits<double>::infinity();
    }
    if (k == 0 || f.time[k] > f.time[k - 1]) {
      recursion.AddInstant(f.time[k]);
      instant_frame.push_back(k);
    }
    std::array<double, 3> v;
    std::copy_n(&f.data[3 * k], 3, v.data());
    recursion.AddFrame(f.weight[k], v);
    if (k + 1 < n && f.time[k + 1] == f.time[k]) continue;
    while (emitted < instant_frame.size() &&
           f.time[k] - f.time[instant_frame[emitted]] >= lag - kStreamTimeSlack) {
      emit(emitted++);
    }
    recursion.Retain(static_cast<int64_t>(emitted));
  }
  while (emitted < instant_frame.size()) emit(emitted++);
  return count > 0 ? sum / count : std::numeric_limits<double>::infinity();
}

// The trial cutoffs' weights, the batch weight first, then the steps below and above it.
template <typename Trial>
double Choose(double batch_weight, double h, Trial trial) {
  const double cutoff = CutoffFromWeight(batch_weight, h);
  double best = batch_weight;
  double best_error = trial(batch_weight);
  for (int i = -kLagAwareStiffer; i < kLagAwareSteps && cutoff > 0; ++i) {
    if (i == 0) continue;
    const double f = cutoff * std::pow(2.0, i / 4.0);
    if (!(f * h < 0.5)) break;  // below the Nyquist frequency only
    const double w = WeightFromCutoff(f, h);
    const double e = trial(w);
    if (e < best_error) {
      best_error = e;
      best = w;
    }
  }
  return best;
}

}  // namespace

double LagAwarePositionWeight(const LagAwareFrames& frames, double batch_alpha, double lag,
                              double median_step, const std::function<bool()>& cancelled) {
  return Choose(batch_alpha, median_step,
                [&](double alpha) { return FixedLagError(alpha, frames, lag, cancelled); });
}

// Orientations are judged on their tangent space about the batch output b: with
// x_k = b_k exp(e_k) and d_k = log(b_k^-1 q_k), eq. (23) linearised at e = 0 (the Jacobians
// taken as identity: they differ from it by the residual and the per-step turn, both small) is
// eq. (22) for the pseudo-positions R_k + d_k, where R_k sums the batch output's relative
// rotations u_i = log(b_i^-1 b_{i+1}) so that its divided second differences are b's own
// angular accelerations (c u_i - a u_{i-1}, eq. 18-19). The trials then cost what position
// trials do, and |e_k| = |x_k - R_k| is the distance to the batch output.
double LagAwareOrientationWeight(const LagAwareFrames& frames, double batch_beta, double lag,
                                 double median_step, const std::function<bool()>& cancelled) {
  const size_t n = frames.time.size();
  std::vector<double> pseudo(3 * n), reference(3 * n);
  Vec3 r = Vec3::Zero();
  for (size_t k = 0; k < n; ++k) {
    const Quat b = LoadQuat(&frames.batch_output[4 * k]).normalized();
    if (k > 0 && frames.time[k] > frames.time[k - 1]) {
      r += Log(LoadQuat(&frames.batch_output[4 * (k - 1)]).normalized().conjugate() * b);
    }
    const Vec3 d = frames.weight[k] > 0
                       ? Log(b.conjugate() * LoadQuat(&frames.data[4 * k]).normalized())
                       : Vec3::Zero();
    for (int i = 0; i < 3; ++i) {
      reference[3 * k + i] = r[i];
      pseudo[3 * k + i] = r[i] + d[i];
    }
  }
  const LagAwareFrames linearised{frames.time, frames.weight, pseudo, reference};
  return LagAwarePositionWeight(linearised, batch_beta, lag, median_step, cancelled);
}

}  // namespace posefair
