// The two terms of a fairing objective, eq. (22)/(23): distance D and energy E, kept apart
// because summaries report both and solvers compare their weighted sum.
#ifndef POSEFAIR_CORE_OBJECTIVE_TERMS_H_
#define POSEFAIR_CORE_OBJECTIVE_TERMS_H_

namespace posefair {

struct ObjectiveTerms {
  double distance = 0;   // D
  double energy = 0;     // E
  double objective = 0;  // D + weight * E, weight being alpha or beta
};

}  // namespace posefair

#endif  // POSEFAIR_CORE_OBJECTIVE_TERMS_H_
