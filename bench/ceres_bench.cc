// posefair_ceres_bench: the same objectives, eq. (22) and (23), handed to Ceres Solver (autodiff
// residuals, quaternion manifold, sparse normal Cholesky) and to posefair, timed in one run.
// Built only when Ceres is installed (scripts/bench.sh installs it); not part of the product.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "ceres/ceres.h"
#include "ceres/manifold.h"
#include "ceres/rotation.h"
#include "core/numerics/quaternion.h"
#include "core/batch/smoother.h"

namespace posefair {
namespace {

// log of a quaternion (w, x, y, z) as a rotation vector, shortest representative, written for
// Ceres' Jets: the series branch keeps derivatives finite at the identity.
template <typename T>
void QuaternionLog(const T q[4], T out[3]) {
  const T sign = q[0] < T(0) ? T(-1) : T(1);
  const T w = sign * q[0];
  const T v[3] = {sign * q[1], sign * q[2], sign * q[3]};
  const T n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  T f;
  if (n2 < T(1e-12) * w * w) {
    f = T(2) / w * (T(1) - n2 / (T(3) * w * w));
  } else {
    const T n = sqrt(n2);
    f = T(2) * atan2(n, w) / n;
  }
  for (int d = 0; d < 3; ++d) out[d] = f * v[d];
}

// a^-1 b for unit quaternions (w, x, y, z).
template <typename T>
void RelativeQuaternion(const T a[4], const T b[4], T out[4]) {
  const T ac[4] = {a[0], -a[1], -a[2], -a[3]};
  ceres::QuaternionProduct(ac, b, out);
}

// sqrt(w) log(q^-1 x): one distance term of eq. (21).
struct DistanceResidual {
  double q[4];
  double sqrt_w;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    const T qt[4] = {T(q[0]), T(q[1]), T(q[2]), T(q[3])};
    T rel[4];
    RelativeQuaternion(qt, x, rel);
    QuaternionLog(rel, r);
    for (int d = 0; d < 3; ++d) r[d] *= T(sqrt_w);
    return true;
  }
};

// sqrt(beta) (c log(x_i^-1 x_{i+1}) - a log(x_{i-1}^-1 x_i)): one energy term of eq. (19).
struct EnergyResidual {
  double a, c, sqrt_beta;
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, T* r) const {
    T rel0[4], rel1[4], u0[3], u1[3];
    RelativeQuaternion(x0, x1, rel0);
    RelativeQuaternion(x1, x2, rel1);
    QuaternionLog(rel0, u0);
    QuaternionLog(rel1, u1);
    for (int d = 0; d < 3; ++d) r[d] = T(sqrt_beta) * (T(c) * u1[d] - T(a) * u0[d]);
    return true;
  }
};

struct PositionDistance {
  double p[3];
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int d = 0; d < 3; ++d) r[d] = x[d] - T(p[d]);
    return true;
  }
};

struct PositionEnergy {
  double a, c, sqrt_alpha;
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, T* r) const {
    for (int d = 0; d < 3; ++d) {
      r[d] = T(sqrt_alpha) * (T(a) * x0[d] - T(a + c) * x1[d] + T(c) * x2[d]);
    }
    return true;
  }
};

double Seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

ceres::Solver::Options CeresOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  o.num_threads = 1;
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-16;
  o.gradient_tolerance = 1e-16;
  o.parameter_tolerance = 1e-16;
  return o;
}

void Compare(int n, double kappa, bool orientations) {
  const double h = 1e-3, weight = kappa * h * h * h * h;
  std::mt19937 rng(42);
  std::normal_distribution<double> pos(0, 0.002), ang(0, 0.5 * 3.14159265358979 / 180);
  std::vector<double> time(n), position(3 * n), orientation(4 * n);
  for (int k = 0; k < n; ++k) {
    const double s = k * h;
    time[k] = s;
    position[3 * k] = 0.3 * std::sin(1.1 * s) + pos(rng);
    position[3 * k + 1] = 0.2 * std::cos(0.7 * s) + pos(rng);
    position[3 * k + 2] = 1.5 + 0.1 * std::sin(2.3 * s) + pos(rng);
    const Quat q = Exp(Vec3(0.8 * std::sin(0.9 * s), 0.5 * std::cos(1.3 * s), 0.6 * s)) *
                   Exp(Vec3(ang(rng), ang(rng), ang(rng)));
    StoreQuat(q, &orientation[4 * k]);
  }

  // posefair, best of three.
  std::vector<double> out(orientations ? 4 * n : 3 * n);
  SmoothingOptions options;
  TrackView view{time, {}, {}, {}};
  TrackOutput to;
  if (orientations) {
    options.beta = weight;
    view.orientation = orientation;
    to.orientation = absl::MakeSpan(out);
  } else {
    options.alpha = weight;
    view.position = position;
    to.position = absl::MakeSpan(out);
  }
  double ours = 1e300, our_objective = 0;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    absl::StatusOr<TrackSummary> s = SmoothTrack(view, options, to);
    ours = std::min(ours, Seconds(t0));
    if (!s.ok()) return;
    our_objective = orientations ? s->orientation.objective : s->position.objective;
  }

  // Ceres on the same objective from the same start (the data).
  std::vector<double> x = orientations ? orientation : position;
  const int width = orientations ? 4 : 3;
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::QuaternionManifold manifold;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    if (orientations) {
      DistanceResidual* d = new DistanceResidual{{orientation[4 * k], orientation[4 * k + 1],
                                                  orientation[4 * k + 2], orientation[4 * k + 3]},
                                                 1.0};
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<DistanceResidual, 3, 4>(d), nullptr, &x[4 * k]);
      problem.SetManifold(&x[4 * k], &manifold);
    } else {
      PositionDistance* d =
          new PositionDistance{{position[3 * k], position[3 * k + 1], position[3 * k + 2]}};
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PositionDistance, 3, 3>(d),
                               nullptr, &x[3 * k]);
    }
  }
  for (int i = 1; i + 1 < n; ++i) {
    const double h0 = time[i] - time[i - 1], h1 = time[i + 1] - time[i];
    const double r = 2.0 / (h0 * h1 * (h0 + h1));
    double* x0 = &x[width * (i - 1)];
    double* x1 = &x[width * i];
    double* x2 = &x[width * (i + 1)];
    if (orientations) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EnergyResidual, 3, 4, 4, 4>(
                                   new EnergyResidual{r * h1, r * h0, std::sqrt(weight)}),
                               nullptr, x0, x1, x2);
    } else {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PositionEnergy, 3, 3, 3, 3>(
                                   new PositionEnergy{r * h1, r * h0, std::sqrt(weight)}),
                               nullptr, x0, x1, x2);
    }
  }
  ceres::Solver::Summary summary;
  ceres::Solve(CeresOptions(), &problem, &summary);
  const double theirs = Seconds(t0);
  const double ceres_objective = 2 * summary.final_cost;  // Ceres minimises half the sum
  std::printf("%-12s %-7s %8d %11.2f %11.2f %8.0fx %12.6g %+13.1e %6d %s\n",
              orientations ? "orientation" : "position", kappa > 1 ? "strong" : "weak", n,
              ours * 1e3, theirs * 1e3, theirs / ours, our_objective,
              (ceres_objective - our_objective) / our_objective,
              static_cast<int>(summary.iterations.size()),
              ceres::TerminationTypeToString(summary.termination_type));
}

}  // namespace
}  // namespace posefair

int main() {
  std::printf("posefair vs Ceres Solver %s on eq. (22)/(23), one thread, h = 1 ms\n",
              CERES_VERSION_STRING);
  std::printf("Ceres: autodiff residuals, QuaternionManifold, SPARSE_NORMAL_CHOLESKY, "
              "tolerances 1e-16 (runs until no progress); time includes problem setup\n");
  std::printf("%-12s %-7s %8s %11s %11s %9s %12s %13s %6s %s\n", "curve", "smooth", "frames",
              "posefair ms", "Ceres ms", "speed-up", "objective", "Ceres rel.", "iters",
              "Ceres end");
  for (bool orientations : {false, true}) {
    for (double kappa : {1.0, 1e3}) {
      for (int n : {10000, 100000}) posefair::Compare(n, kappa, orientations);
    }
  }
  return 0;
}
