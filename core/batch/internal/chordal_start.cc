// The chordal start: one factorisation of the position band, four right-hand sides.
#include "core/batch/internal/chordal_start.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/numerics/internal/energy_band.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

double Dot4(const double* a, const double* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}

// The chordal start at p.beta; the smallest |z_j| into `shortest`.
absl::Status ChordAtWeight(const OrientationProblem& p, absl::Span<const double> hemisphere,
                           absl::Span<double> x, double& shortest) {
  const Timeline& tl = *p.timeline;
  // The hemisphere's instant j, signed to continue instant j - 1's (the forward pass visits the
  // instants in order).
  double reference[4] = {hemisphere[0], hemisphere[1], hemisphere[2], hemisphere[3]};
  auto aligned_data = [&](int64_t j, double* b) {
    const double* h = &hemisphere[4 * j];
    const double s = Dot4(h, reference) < 0 ? -1.0 : 1.0;
    for (int d = 0; d < 4; ++d) reference[d] = s * h[d];
    b[0] = b[1] = b[2] = b[3] = 0;
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      const double w = p.weight.empty() ? 1.0 : p.weight[k];
      if (w == 0) continue;
      const double* q = &p.data[4 * k];
      const double f = (Dot4(q, reference) < 0 ? -w : w) / std::sqrt(Dot4(q, q));
      for (int d = 0; d < 4; ++d) b[d] += f * q[d];
    }
  };
  absl::StatusOr<PentadiagonalFactor> band =
      FactorEnergyBandForward<4>(tl, p.weight, p.beta, x.data(), 4, aligned_data);
  if (!band.ok()) return band.status();
  shortest = std::numeric_limits<double>::infinity();
  band->BackSubstitute<4>(x.data(), 4, [&](int64_t j, const double* z, double) {
    double* out = &x[4 * j];
    const double* h = &hemisphere[4 * j];
    const double n = std::sqrt(Dot4(z, z));
    shortest = std::min(shortest, n);
    if (!(n >= kMinChordNorm)) {
      for (int d = 0; d < 4; ++d) out[d] = h[d];
      return;
    }
    const double f = (Dot4(z, h) < 0 ? -1.0 : 1.0) / n;
    for (int d = 0; d < 4; ++d) out[d] = f * z[d];
  });
  return absl::OkStatus();
}

}  // namespace

absl::Status ChordalStart(const OrientationProblem& p, absl::Span<const double> hemisphere,
                          absl::Span<double> x) {
  OrientationProblem at = p;
  for (int softer = 0;; ++softer, at.beta /= kSofterChordFactor) {
    double shortest = 0;
    RETURN_IF_ERROR(ChordAtWeight(at, hemisphere, x, shortest));
    if (shortest >= kFollowingChordNorm || softer == kMaxSofterChords) return absl::OkStatus();
  }
}

}  // namespace posefair
