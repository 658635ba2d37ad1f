// The two terms of a fairing objective, eq. (22)/(23): distance D and energy E, kept apart
// because summaries report both and solvers compare their weighted sum.
#ifndef POSEFAIR_CORE_BATCH_INTERNAL_OBJECTIVE_TERMS_H_
#define POSEFAIR_CORE_BATCH_INTERNAL_OBJECTIVE_TERMS_H_

#include <cmath>
#include <cstdint>

namespace posefair {

struct ObjectiveTerms {
  double distance = 0;   // D
  double energy = 0;     // E
  double objective = 0;  // D + weight * E, weight being alpha or beta
  // The unweighted residual lengths |p_k - x| or |log(q_k^-1 x)| over frames with positive
  // weight: at the output they are the corrections the summary reports.
  double max_residual = 0;
  double sum_squared_residual = 0;
  int64_t residual_count = 0;

  void AddResidual(double squared_length) {
    sum_squared_residual += squared_length;
    ++residual_count;
    if (squared_length > max_residual * max_residual) max_residual = std::sqrt(squared_length);
  }
  double rms_residual() const {
    return residual_count > 0 ? std::sqrt(sum_squared_residual / residual_count) : 0;
  }
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_BATCH_INTERNAL_OBJECTIVE_TERMS_H_
