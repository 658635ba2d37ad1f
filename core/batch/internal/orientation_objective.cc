// One sweep over instants evaluates residuals of eq. (23), their Jacobians and the band of
// J^T J; every solver and diagnostic goes through it, so the gradient has one definition.
#include "core/batch/internal/orientation_objective.h"

#include <algorithm>

namespace posefair {
namespace {

// [v]x^2 = v v^T - |v|^2 I: six multiplies instead of a 3x3 product.
Mat3 HatSquared(const Vec3& v) {
  Mat3 m = v * v.transpose();
  m.diagonal().array() -= v.squaredNorm();
  return m;
}

// Jr^-1(v)^T Jr^-1(v) = Jl^-1(v)^T Jl^-1(v) in closed form. With S = I + k H^2 (H = [v]x), the
// inverses are S +- H/2; S commutes with H and H^4 = -|v|^2 H^2, so the product is
// I + (2k - 1/4 - k^2 |v|^2) H^2.
Mat3 JacobianGram(const Vec3& v, double k, const Mat3& h2) {
  Mat3 m = (2 * k - 0.25 - k * k * v.squaredNorm()) * h2;
  m.diagonal().array() += 1;
  return m;
}

// The Hessian of |log(q^-1 x exp(w))|^2 / 2 at w = 0, r = log(q^-1 x): I + k [r]x^2, positive
// definite for |r| < pi. Beyond kMaxExactCurvatureAngle its across-r eigenvalue (t/2) cot(t/2)
// falls towards 0 and the pivots with it, so a residual that large (a glitch) keeps the
// Gauss-Newton block, which stays >= I.
constexpr double kMaxExactCurvatureAngle = 1.0;

Mat3 DataCurvature(const Vec3& r) {
  const double t2 = r.squaredNorm();
  const double k = JacobianInverseCoefficient(t2);
  const Mat3 h2 = HatSquared(r);
  if (t2 > kMaxExactCurvatureAngle * kMaxExactCurvatureAngle) return JacobianGram(r, k, h2);
  Mat3 m = k * h2;
  m.diagonal().array() += 1;
  return m;
}

// A relative rotation u = log(x_i^-1 x_{i+1}) and the coefficient k of
// Jr^-1(u) = I + [u]x/2 + k [u]x^2. Its Jacobians are Jr^-1(u) in the perturbation of x_{i+1}
// and -Jl^-1(u) in that of x_i, Jl^-1(u) = I - [u]x/2 + k [u]x^2; the gradient only applies
// their transposes (vector formulas), and the matrices are formed only for the normal matrix.
struct RelativeRotation {
  Vec3 u = Vec3::Zero();
  double k = 1.0 / 12;
  Mat3 jr_inv = Mat3::Identity();
  Mat3 jl_inv = Mat3::Identity();
  Mat3 gram = Mat3::Identity();
};

RelativeRotation Relative(const double* a, const double* b, bool jacobians, bool matrices) {
  RelativeRotation r;
  r.u = Log(LoadQuat(a).conjugate() * LoadQuat(b));
  if (jacobians) r.k = JacobianInverseCoefficient(r.u.squaredNorm());
  if (matrices) {
    const Mat3 h2 = HatSquared(r.u);
    Mat3 sym = r.k * h2;
    sym.diagonal().array() += 1;
    const Mat3 half_h = Hat(0.5 * r.u);
    r.jr_inv = sym + half_h;
    r.jl_inv = sym - half_h;
    r.gram = JacobianGram(r.u, r.k, h2);
  }
  return r;
}

// The second-order part of lambda . log(exp(-w_a) exp(u) exp(w_b)) that is linear in u, as
// 1/2 w^T M w over (w_a, w_b): M = [N 2N; 2N N] with N = (sym(lambda u^T) - (lambda . u) I) / 6,
// from the BCH terms [A,[A,u]]/12, [C,[C,u]]/12, [[A,u],C]/4, [A,[u,C]]/12 and [u,[A,C]]/12
// (A = -w_a, C = w_b). Check: w_a = w_b = w gives Ad_exp(-w) u's w x (w x u) / 2.
Mat3 BchCurvature(const Vec3& lambda, const Vec3& u) {
  Mat3 n = 0.5 * (lambda * u.transpose() + u * lambda.transpose());
  n.diagonal().array() -= lambda.dot(u);
  return n / 6;
}

// Jr^-1(u)^T e (sign = +1) or Jl^-1(u)^T e (sign = -1): e - sign u x e / 2 + k (u (u.e) - |u|^2 e).
Vec3 ApplyTransposedJacobian(const RelativeRotation& r, double sign, const Vec3& e) {
  return e - (0.5 * sign) * r.u.cross(e) + r.k * (r.u * r.u.dot(e) - r.u.squaredNorm() * e);
}

// [v]x M, column by column: three cross products.
Mat3 CrossColumns(const Vec3& v, const Mat3& m) {
  Mat3 out;
  out.col(0) = v.cross(m.col(0));
  out.col(1) = v.cross(m.col(1));
  out.col(2) = v.cross(m.col(2));
  return out;
}

// The partial row of an instant while energy terms are still arriving.
struct PartialRow {
  Vec3 grad = Vec3::Zero();
  BlockBandRow row = BlockBandRow::Zero();
};

// Instant i's distance terms, eq. (21): r = log(q_k^-1 x_i), dr/dw_i = Jr^-1(r), into the terms
// and, with jacobians, the instant's gradient (and normal block).
void AddDistanceTerms(const OrientationProblem& p, absl::Span<const double> x, int64_t i,
                      bool jacobians, bool normal, ObjectiveTerms& terms, PartialRow& here) {
  const Timeline& tl = *p.timeline;
  const Quat xi = LoadQuat(&x[4 * i]);
  for (int64_t k = tl.FrameBegin(i); k < tl.FrameBegin(i + 1); ++k) {
    const double w = p.weight.empty() ? 1.0 : p.weight[k];
    if (w == 0) continue;
    const Vec3 r = Log(LoadQuat(&p.data[4 * k]).conjugate() * xi);
    const double r2 = r.squaredNorm();
    terms.distance += w * r2;
    terms.AddResidual(r2);
    if (!jacobians) continue;
    // dr/dw_i = Jr^-1(r), and Jr^-1(r)^T r = r (both [r]x terms vanish on r).
    here.grad.noalias() += (2 * w) * r;
    if (normal) {
      // The exact Hessian of |r|^2, not Gauss-Newton's 2 Jr^-1^T Jr^-1: x exp(t w) is a
      // geodesic, so it is 2 Hess(d^2/2) = 2 (P_r + (t/2) cot(t/2) (I - P_r)), t = |r|,
      // which is 2 (I + k [r]x^2) with k = JacobianInverseCoefficient(t^2). Gauss-Newton
      // overstates the curvature across r by t^2/6, and its steps converge only linearly
      // at about that rate (1e-5 at 0.5 degree noise).
      here.row.diag.noalias() += (2 * w) * DataCurvature(r);
    }
  }
}

// Energy term i's share of the normal matrix (times g2 = 2 beta) on the rows of instants i-1,
// i and i+1, with s its divided difference, e its angular acceleration and prev, cur the
// relative rotations u_{i-1}, u_i; A = a Jl^-1(u_{i-1}) and C = c Jr^-1(u_i) as in the gradient.
void AddEnergyNormal(const SecondDifference& s, const Vec3& e, const RelativeRotation& prev,
                     const RelativeRotation& cur, double g2, OrientationRows rows,
                     PartialRow& before, PartialRow& here, PartialRow& after) {
  const Mat3 ja = s.a * prev.jl_inv;
  const Mat3 jc = s.c * cur.jr_inv;
  const Mat3 ata = (s.a * s.a) * prev.gram;  // A^T A
  const Mat3 ctc = (s.c * s.c) * cur.gram;   // C^T C
  const Mat3 p_ca = jc.transpose().lazyProduct(ja);
  const Mat3 ea = CrossColumns(e, ja);  // [e]x A
  const Mat3 ec = CrossColumns(e, jc);  // [e]x C
  const Mat3 m = ea + ec;
  Mat3 ee = -e * e.transpose();  // -[e]x^2 = |e|^2 I - e e^T
  ee.diagonal().array() += e.squaredNorm();
  before.row.diag.noalias() += g2 * ata;
  after.row.diag.noalias() += g2 * ctc;
  after.row.sub2.noalias() += g2 * p_ca;                           // C^T A
  here.row.sub1.noalias() -= g2 * (ea + ata + p_ca);               // ([e]x - A - C)^T A
  after.row.sub1.noalias() -= g2 * (ec.transpose() + p_ca + ctc);  // C^T ([e]x - A - C)
  here.row.diag.noalias() +=
      g2 * (ee + m + m.transpose() + ata + ctc + p_ca + p_ca.transpose());
  if (rows == OrientationRows::kJacobianProduct) return;
  // Beyond 2 J^T J: the residual's curvature that does not shrink with u. By BCH,
  // log(exp(-d_i) exp(u) exp(d_j)) holds -d_i x d_j / 2, so 2 beta e . d2e adds
  // beta c [e]x to H(i,i+1) and -beta a [e]x to H(i-1,i). J^T J alone converges
  // only linearly at a rate ~|e| h^2 (1e-3 on noisy mocap); with it, at ~|u| times that.
  const Mat3 eh = Hat(e);
  here.row.sub1.noalias() += (0.5 * g2 * s.a) * eh;   // H(i,i-1) = H(i-1,i)^T
  after.row.sub1.noalias() -= (0.5 * g2 * s.c) * eh;  // H(i+1,i) = H(i,i+1)^T
  if (rows == OrientationRows::kExact) {
    // The rest of e . d2e to first order in u: what the smooth (low-frequency)
    // directions see, where D2 w is small and these terms are not.
    const Mat3 n_prev = BchCurvature(-s.a * e, prev.u);
    const Mat3 n_cur = BchCurvature(s.c * e, cur.u);
    before.row.diag.noalias() += g2 * n_prev;
    here.row.diag.noalias() += g2 * (n_prev + n_cur);
    after.row.diag.noalias() += g2 * n_cur;
    here.row.sub1.noalias() += (2 * g2) * n_prev;
    after.row.sub1.noalias() += (2 * g2) * n_cur;
  }
}

class StoringSink : public OrientationRowSink {
 public:
  StoringSink(absl::Span<double> grad, absl::Span<BlockBandRow> normal,
              const std::function<bool()>& cancelled)
      : grad_(grad), normal_(normal), cancelled_(cancelled) {}
  bool Abandon() override { return cancelled_ && cancelled_(); }
  void Row(int64_t j, const Vec3& g, BlockBandRow& row) override {
    if (!grad_.empty()) std::copy_n(g.data(), 3, &grad_[3 * j]);
    if (!normal_.empty()) normal_[j] = row;
  }

 private:
  absl::Span<double> grad_;
  absl::Span<BlockBandRow> normal_;
  const std::function<bool()>& cancelled_;
};

}  // namespace

// One fused streaming pass (residuals, Jacobians, gradient, normal rows, handed to the sink row
// by row): split into passes it would read the iterate and write the rows more than once, and
// memory traffic is what an iteration costs. The per-term work is in the helpers above.
ObjectiveTerms SweepOrientation(const OrientationProblem& p, absl::Span<const double> x,
                                OrientationRowSink* sink) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  const bool jacobians = sink != nullptr;
  const bool normal = jacobians && sink->wants_normal();
  const OrientationRows rows = normal ? sink->rows() : OrientationRows::kGaussNewton;
  const double g2 = 2 * p.beta;
  ObjectiveTerms terms;
  // Energy term i touches instants i-1, i, i+1, so instant j is final once term j+1 is in:
  // three partial rows in a ring are all the state.
  PartialRow ring[3];
  auto slot = [&ring](int64_t j) -> PartialRow& { return ring[j % 3]; };
  RelativeRotation prev;  // u_{i-1}
  for (int64_t i = 0; i < m; ++i) {
    if ((i & 4095) == 4095 && jacobians && sink->Abandon()) return terms;
    if (i + 1 < m) slot(i + 1) = PartialRow();
    if (i == 0) slot(0) = PartialRow();
    PartialRow& here = slot(i);

    // Distance terms of instant i, eq. (21).
    if (!p.data.empty()) AddDistanceTerms(p, x, i, jacobians, normal, terms, here);

    // Energy term i, eq. (18-19): omega'_i = c u_i - a u_{i-1}, touching w_{i-1}, w_i, w_{i+1}.
    const RelativeRotation cur =
        i + 1 < m ? Relative(&x[4 * i], &x[4 * (i + 1)], jacobians, normal) : RelativeRotation();
    if (i >= 1 && i + 1 < m) {
      const SecondDifference s = tl.Difference(i);
      const Vec3 e = s.c * cur.u - s.a * prev.u;
      terms.energy += e.squaredNorm();
      if (jacobians) {
        // de/dw_{i-1} = A = a Jl^-1(u_{i-1}), de/dw_{i+1} = C = c Jr^-1(u_i) and, because
        // Jr^-1(u) - Jl^-1(u) = [u]x exactly, de/dw_i = -c Jl^-1(u_i) - a Jr^-1(u_{i-1}) =
        // [e]x - A - C. That identity leaves one general 3x3 product per term instead of four.
        const Vec3 ga = s.a * ApplyTransposedJacobian(prev, -1, e);  // A^T e
        const Vec3 gc = s.c * ApplyTransposedJacobian(cur, +1, e);   // C^T e
        PartialRow& before = slot(i - 1);
        PartialRow& after = slot(i + 1);
        before.grad.noalias() += g2 * ga;
        here.grad.noalias() -= g2 * (ga + gc);  // ([e]x)^T e = 0
        after.grad.noalias() += g2 * gc;
        if (normal) AddEnergyNormal(s, e, prev, cur, g2, rows, before, here, after);
      }
    }
    prev = cur;
    if (jacobians && i >= 1) sink->Row(i - 1, slot(i - 1).grad, slot(i - 1).row);
  }
  if (jacobians && m >= 1) sink->Row(m - 1, slot(m - 1).grad, slot(m - 1).row);
  terms.objective = terms.distance + p.beta * terms.energy;
  return terms;
}

ObjectiveTerms LinearizeOrientation(const OrientationProblem& p, absl::Span<const double> x,
                                    absl::Span<double> grad, absl::Span<BlockBandRow> normal,
                                    const std::function<bool()>& cancelled) {
  if (grad.empty() && normal.empty()) return SweepOrientation(p, x, nullptr);
  StoringSink sink(grad, normal, cancelled);
  return SweepOrientation(p, x, &sink);
}

}  // namespace posefair
