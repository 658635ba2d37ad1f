// One sweep over instants evaluates residuals of eq. (23), their Jacobians and the band of
// J^T J; every solver and diagnostic goes through it, so the gradient has one definition.
#include "core/orientation_objective.h"

#include <algorithm>

namespace posefair {
namespace {

// A relative rotation u = log(x_i^-1 x_{i+1}) with the Jacobians of u in the right
// perturbations of x_i (-Jl^-1(u)) and of x_{i+1} (Jr^-1(u)).
struct RelativeRotation {
  Vec3 u = Vec3::Zero();
  Mat3 jr_inv = Mat3::Identity();
  Mat3 jl_inv = Mat3::Identity();
};

RelativeRotation Relative(const double* a, const double* b, bool jacobians) {
  RelativeRotation r;
  r.u = Log(LoadQuat(a).conjugate() * LoadQuat(b));
  if (jacobians) {
    const Mat3 h = Hat(r.u);
    const Mat3 sym =
        Mat3::Identity() + JacobianInverseCoefficient(r.u.squaredNorm()) * h.lazyProduct(h);
    r.jr_inv = sym + 0.5 * h;
    r.jl_inv = sym - 0.5 * h;
  }
  return r;
}

// s * A^T B, evaluated coefficient-wise in place (no temporaries, no out-of-line kernel).
void AddScaledAtB(double s, const Mat3& a, const Mat3& b, Mat3& out) {
  out.noalias() += s * a.transpose().lazyProduct(b);
}

// The partial row of an instant while energy terms are still arriving.
struct PartialRow {
  Vec3 grad = Vec3::Zero();
  BlockBandRow row;
};

class StoringSink : public OrientationRowSink {
 public:
  StoringSink(absl::Span<double> grad, absl::Span<BlockBandRow> normal)
      : grad_(grad), normal_(normal) {}
  void Row(int64_t j, const Vec3& g, BlockBandRow& row) override {
    if (!grad_.empty()) std::copy_n(g.data(), 3, &grad_[3 * j]);
    if (!normal_.empty()) normal_[j] = row;
  }

 private:
  absl::Span<double> grad_;
  absl::Span<BlockBandRow> normal_;
};

}  // namespace

ObjectiveTerms SweepOrientation(const OrientationProblem& p, absl::Span<const double> x,
                                OrientationRowSink* sink) {
  const Timeline& tl = *p.timeline;
  const int64_t m = tl.size();
  const bool jacobians = sink != nullptr;
  const double g2 = 2 * p.beta;
  ObjectiveTerms terms;
  // Energy term i touches instants i-1, i, i+1, so instant j is final once term j+1 is in:
  // three partial rows in a ring are all the state.
  PartialRow ring[3];
  auto slot = [&ring](int64_t j) -> PartialRow& { return ring[j % 3]; };
  RelativeRotation prev;  // u_{i-1}
  for (int64_t i = 0; i < m; ++i) {
    if (i + 1 < m) slot(i + 1) = PartialRow();
    if (i == 0) slot(0) = PartialRow();
    PartialRow& here = slot(i);

    // Distance terms of instant i, eq. (21): r = log(q_k^-1 x_i), dr/dw_i = Jr^-1(r).
    if (!p.data.empty()) {
      const Quat xi = LoadQuat(&x[4 * i]);
      for (int64_t k = tl.FrameBegin(i); k < tl.FrameBegin(i + 1); ++k) {
        const double w = p.weight.empty() ? 1.0 : p.weight[k];
        if (w == 0) continue;
        const Vec3 r = Log(LoadQuat(&p.data[4 * k]).conjugate() * xi);
        terms.distance += w * r.squaredNorm();
        if (!jacobians) continue;
        const Mat3 j_r = RightJacobianInverse(r);
        here.grad.noalias() += (2 * w) * (j_r.transpose() * r);
        AddScaledAtB(2 * w, j_r, j_r, here.row.diag);
      }
    }

    // Energy term i, eq. (18-19): omega'_i = c u_i - a u_{i-1}, touching w_{i-1}, w_i, w_{i+1}.
    const RelativeRotation cur =
        i + 1 < m ? Relative(&x[4 * i], &x[4 * (i + 1)], jacobians) : RelativeRotation();
    if (i >= 1 && i + 1 < m) {
      const SecondDifference s = tl.Difference(i);
      const Vec3 e = s.c * cur.u - s.a * prev.u;
      terms.energy += e.squaredNorm();
      if (jacobians) {
        const Mat3 ja = s.a * prev.jl_inv;                     // d e / d w_{i-1}
        const Mat3 jb = -s.c * cur.jl_inv - s.a * prev.jr_inv;  // d e / d w_i
        const Mat3 jc = s.c * cur.jr_inv;                      // d e / d w_{i+1}
        PartialRow& before = slot(i - 1);
        PartialRow& after = slot(i + 1);
        before.grad.noalias() += g2 * (ja.transpose() * e);
        here.grad.noalias() += g2 * (jb.transpose() * e);
        after.grad.noalias() += g2 * (jc.transpose() * e);
        AddScaledAtB(g2, ja, ja, before.row.diag);
        AddScaledAtB(g2, jb, jb, here.row.diag);
        AddScaledAtB(g2, jc, jc, after.row.diag);
        AddScaledAtB(g2, jb, ja, here.row.sub1);
        AddScaledAtB(g2, jc, jb, after.row.sub1);
        AddScaledAtB(g2, jc, ja, after.row.sub2);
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
                                    absl::Span<double> grad, absl::Span<BlockBandRow> normal) {
  if (grad.empty() && normal.empty()) return SweepOrientation(p, x, nullptr);
  StoringSink sink(grad, normal);
  return SweepOrientation(p, x, &sink);
}

}  // namespace posefair
