// Hemisphere bookkeeping by dot products of packed (w, x, y, z) quaternions.
#include "core/batch/internal/sign.h"

namespace posefair {
namespace {

double Dot(const double* a, const double* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}

void Negate(double* q) {
  for (int d = 0; d < 4; ++d) q[d] = -q[d];
}

bool Usable(absl::Span<const double> weight, size_t k) { return weight.empty() || weight[k] > 0; }

}  // namespace

void SignOutput(OutputSign mode, const double* input, const double* previous, double* q) {
  double reference_dot;
  if (mode == OutputSign::kMatchInput && input != nullptr) {
    reference_dot = Dot(q, input);
  } else if (previous != nullptr) {
    reference_dot = Dot(q, previous);
  } else {
    reference_dot = q[0];  // the first frame: w >= 0
  }
  if (reference_dot < 0) Negate(q);
}

void ApplyOutputSign(OutputSign mode, absl::Span<const double> in, absl::Span<const double> weight,
                     absl::Span<double> out) {
  const size_t n = out.size() / 4;
  for (size_t k = 0; k < n; ++k) {
    SignOutput(mode, Usable(weight, k) ? &in[4 * k] : nullptr, k > 0 ? &out[4 * (k - 1)] : nullptr,
               &out[4 * k]);
  }
}

int64_t CountSignFlips(absl::Span<const double> in, absl::Span<const double> weight) {
  int64_t flips = 0;
  const size_t n = in.size() / 4;
  for (size_t k = 1; k < n; ++k) {
    if (Usable(weight, k) && Usable(weight, k - 1) && Dot(&in[4 * k], &in[4 * (k - 1)]) < 0) {
      ++flips;
    }
  }
  return flips;
}

}  // namespace posefair
