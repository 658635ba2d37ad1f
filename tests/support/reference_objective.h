// Independent, deliberately naive evaluations of eq. (22) and (23) for tests: written from
// method.md without core's Timeline or sweeps, so the solvers are checked against a second
// reading of the formulas. Unknowns are per frame; tracks must have distinct times.
#ifndef POSEFAIR_TESTS_SUPPORT_REFERENCE_OBJECTIVE_H_
#define POSEFAIR_TESTS_SUPPORT_REFERENCE_OBJECTIVE_H_

#include <vector>

#include "tests/support/test_support.h"

namespace posefair::testing {

// F = sum w |p - x|^2 + alpha sum |divided second difference of x|^2.
double ReferencePositionObjective(const Curve& data, const std::vector<double>& x, double alpha);

// G = sum w |log(q^-1 x)|^2 + beta sum |omega'|^2 (x: 4 per frame).
double ReferenceOrientationObjective(const Curve& data, const std::vector<double>& x, double beta);

// Central finite differences of the reference objectives: over coordinates for positions, over
// right perturbations x_k exp(d e_c) for orientations. 3 per frame.
std::vector<double> FiniteDifferencePositionGradient(const Curve& data, const std::vector<double>& x,
                                                     double alpha, double step = 1e-6);
std::vector<double> FiniteDifferenceOrientationGradient(const Curve& data,
                                                        const std::vector<double>& x, double beta,
                                                        double step = 1e-6);

double NormOf(const std::vector<double>& v);

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_REFERENCE_OBJECTIVE_H_
