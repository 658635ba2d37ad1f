// One sweep over instants evaluates residuals of eq. (23), their Jacobians and the band of
// J^T J; every solver and diagnostic goes through it, so the gradient has one definition.
#include "core/orientation_objective.h"

#include <algorithm>

#include "core/quaternion.h"

namespace posefair {
namespace {

// A relative rotation u = log(x_i^-1 x_{i+1}) with the Jacobians of u in the right
// perturbations of x_i (-Jl^-1(u)) and of x_{i+1} (Jr^-1(u)).
struct RelativeRotation {
  Vec3 u;
  Mat3 jr_inv;
  Mat3 jl_inv;
};

RelativeRotation Relative(const double* a, const double* b, bool jacobians) {
  RelativeRotation r;
  r.u = Log(LoadQuat(a).conjugate() * LoadQuat(b));
  if (jacobians) {
    const Mat3 h = Hat(r.u);
    const Mat3 sym = Mat3::Identity() + JacobianInverseCoefficient(r.u.squaredNorm()) * (h * h);
    r.jr_inv = sym + 0.5 * h;
    r.jl_inv = sym - 0.5 * h;
  }
  return r;
}

}  // namespace

double LinearizeOrientation(const OrientationProblem& p, absl::Span<const double> x,
                            absl::Span<double> grad, absl::Span<BlockBandRow> normal) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  const bool want_grad = !grad.empty();
  const bool want_normal = !normal.empty();
  const bool jacobians = want_grad || want_normal;
  if (want_grad) std::fill(grad.begin(), grad.end(), 0.0);
  if (want_normal) std::fill(normal.begin(), normal.end(), BlockBandRow());
  using Map3 = Eigen::Map<Vec3>;

  // Distance terms, eq. (21): r = log(q_k^-1 x_j), dr/dw_j = Jr^-1(r).
  double distance = 0;
  for (int64_t j = 0; j < m && !p.data.empty(); ++j) {
    const Quat xj = LoadQuat(&x[4 * j]);
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = p.weight.empty() ? 1.0 : p.weight[k];
      if (w == 0) continue;
      const Vec3 r = Log(LoadQuat(&p.data[4 * k]).conjugate() * xj);
      distance += w * r.squaredNorm();
      if (!jacobians) continue;
      const Mat3 j_r = RightJacobianInverse(r);
      if (want_grad) Map3(&grad[3 * j]).noalias() += (2 * w) * (j_r.transpose() * r);
      if (want_normal) normal[j].diag.noalias() += (2 * w) * (j_r.transpose() * j_r);
    }
  }

  // Energy terms, eq. (18-19): omega'_i = c u_i - a u_{i-1}, touching w_{i-1}, w_i, w_{i+1}.
  double energy = 0;
  if (m >= 3 && p.beta > 0) {
    const double g2 = 2 * p.beta;
    RelativeRotation prev = Relative(&x[0], &x[4], jacobians);
    for (int64_t i = 1; i + 1 < m; ++i) {
      const RelativeRotation cur = Relative(&x[4 * i], &x[4 * (i + 1)], jacobians);
      const SecondDifference s = tl.Difference(i);
      const Vec3 e = s.c * cur.u - s.a * prev.u;
      energy += e.squaredNorm();
      if (jacobians) {
        const Mat3 ja = s.a * prev.jl_inv;                     // d e / d w_{i-1}
        const Mat3 jb = -s.c * cur.jl_inv - s.a * prev.jr_inv;  // d e / d w_i
        const Mat3 jc = s.c * cur.jr_inv;                      // d e / d w_{i+1}
        if (want_grad) {
          Map3(&grad[3 * (i - 1)]).noalias() += g2 * (ja.transpose() * e);
          Map3(&grad[3 * i]).noalias() += g2 * (jb.transpose() * e);
          Map3(&grad[3 * (i + 1)]).noalias() += g2 * (jc.transpose() * e);
        }
        if (want_normal) {
          normal[i - 1].diag.noalias() += g2 * (ja.transpose() * ja);
          normal[i].diag.noalias() += g2 * (jb.transpose() * jb);
          normal[i + 1].diag.noalias() += g2 * (jc.transpose() * jc);
          normal[i].sub1.noalias() += g2 * (jb.transpose() * ja);
          normal[i + 1].sub1.noalias() += g2 * (jc.transpose() * jb);
          normal[i + 1].sub2.noalias() += g2 * (jc.transpose() * ja);
        }
      }
      prev = cur;
    }
  }
  return distance + p.beta * energy;
}

double OrientationDistance(const OrientationProblem& problem, absl::Span<const double> x) {
  OrientationProblem d = problem;
  d.beta = 0;
  return LinearizeOrientation(d, x, {}, {});
}

double OrientationEnergy(const Timeline& timeline, absl::Span<const double> x) {
  OrientationProblem e;  // no data: D vanishes and G = E
  e.timeline = &timeline;
  e.beta = 1;
  return LinearizeOrientation(e, x, {}, {});
}

}  // namespace posefair
