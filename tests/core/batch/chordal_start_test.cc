// The chordal start against the exact optimum of eq. (23) at every strength, its indifference
// to the data's signs, the hemisphere it answers in, and its refusal of a singular band.
#include "core/batch/internal/chordal_start.h"

#include <cmath>
#include <random>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/batch/internal/orientation_fairing.h"
#include "core/numerics/cutoff.h"
#include "gtest/gtest.h"
#include "tests/support/reference_objective.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

// 3 s of tracked rotations at steps of h (jittered by 30%), with 0.5 degree of noise, one
// missing frame and one down-weighted.
Curve Tracked(unsigned seed, double h = 0.01) {
  Curve c = SyntheticCurve(static_cast<int>(3 / h), h, false, true);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3 * h, 0.3 * h);
  for (size_t k = 1; k < c.frames(); ++k) c.time[k] = c.time[k - 1] + h + u(rng);
  AddNoise(c, seed, 0, 0.5 * 3.14159265358979 / 180);
  c.weight.assign(c.frames(), 1.0);
  c.weight[40] = 0;
  c.weight[41] = 0.25;
  return c;
}

struct Solved {
  std::vector<double> start, optimum;
};

// The chordal start and the exact optimum (to relative gradient 1e-13) of one curve.
Solved Solve(const Curve& c, double beta) {
  const Timeline tl(c.time);
  const OrientationProblem p{&tl, c.orientation, c.weight, beta};
  Solved s{std::vector<double>(c.orientation.size()), c.orientation};
  const absl::Status started = ChordalStart(p, c.orientation, absl::MakeSpan(s.start));
  EXPECT_TRUE(started.ok()) << started;
  SolverControl control;
  control.tolerance = 1e-13;
  const absl::StatusOr<SolverReport> r =
      SolveOrientationsExact(p, {}, control, absl::MakeSpan(s.optimum));
  EXPECT_TRUE(r.ok()) << r.status();
  // (orientation_fairing_test checks such optima against an independent objective.)
  if (r.ok()) {
    EXPECT_EQ(r->termination, TerminationType::kConvergence) << r->message;
  }
  return s;
}

double MaxAngle(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0;
  for (size_t j = 0; 4 * j < a.size(); ++j) {
    worst = std::max(worst, AngleBetween(LoadQuat(&a[4 * j]), LoadQuat(&b[4 * j])));
  }
  return worst;
}

// The start's error grows with the strength and with the turn per step (the curve turns at
// ~1 rad/s). Measured: at 100 Hz 5e-7 rad for alpha/h^4 = 1 and 4e-5 for 1e3; at 1 kHz 1e-7
// for 1e3, 2e-6 for 1e5 and 5e-5 for 1e7 (a ~1 Hz cutoff). The data are 9e-3 rad off.
TEST(ChordalStartTest, LandsNextToTheOptimumAtTrackingStrengths) {
  struct Case {
    double h, kappa, max_angle;
  };
  for (const Case& t : {Case{0.01, 1, 1e-6}, Case{0.01, 1e3, 1e-4}, Case{0.001, 1e3, 1e-6},
                        Case{0.001, 1e5, 1e-5}, Case{0.001, 1e7, 1e-4}}) {
    const Curve c = Tracked(5, t.h);
    const double beta = t.kappa * std::pow(t.h, 4);
    const Solved s = Solve(c, beta);
    const std::string name = absl::StrCat("h ", t.h, ", alpha/h^4 ", t.kappa);
    EXPECT_LT(MaxAngle(s.start, s.optimum), t.max_angle) << name;
    const double g_start = ReferenceOrientationObjective(c, s.start, beta);
    const double g_optimum = ReferenceOrientationObjective(c, s.optimum, beta);
    EXPECT_LT(g_start - g_optimum, 1e-5 * g_optimum) << name;
  }
}

TEST(ChordalStartTest, IgnoresTheDataSignsAndAnswersInTheGivenHemisphere) {
  const Curve c = Tracked(6);
  const Timeline tl(c.time);
  const double beta = 1e3 * std::pow(0.01, 4);
  Curve flipped = c;
  std::vector<double> hemisphere = c.orientation;
  for (size_t k = 0; k < c.frames(); ++k) {
    if (k % 3 == 1) {
      for (int d = 0; d < 4; ++d) flipped.orientation[4 * k + d] *= -1;
    }
    if (k % 5 == 2) {
      for (int d = 0; d < 4; ++d) hemisphere[4 * k + d] *= -1;
    }
  }
  std::vector<double> plain(c.orientation.size()), signed_data(c.orientation.size());
  ASSERT_TRUE(ChordalStart({&tl, c.orientation, c.weight, beta}, c.orientation,
                           absl::MakeSpan(plain))
                  .ok());
  ASSERT_TRUE(ChordalStart({&tl, flipped.orientation, c.weight, beta}, hemisphere,
                           absl::MakeSpan(signed_data))
                  .ok());
  EXPECT_LT(MaxAngle(plain, signed_data), 1e-12);
  for (size_t j = 0; j < c.frames(); ++j) {
    const Quat got = LoadQuat(&signed_data[4 * j]);
    EXPECT_NEAR(got.norm(), 1, 1e-15) << j;
    EXPECT_GT(got.dot(LoadQuat(&hemisphere[4 * j])), 0) << "instant " << j;
  }
}

TEST(ChordalStartTest, RefusesABandThatOneObservedInstantCannotPin) {
  Curve c = Tracked(7);
  c.weight.assign(c.frames(), 0.0);
  c.weight[10] = 1;
  const Timeline tl(c.time);
  std::vector<double> x(c.orientation.size());
  const absl::Status s =
      ChordalStart({&tl, c.orientation, c.weight, 1e-8}, c.orientation, absl::MakeSpan(x));
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition) << s;
}

// A 20 s steady turn (1 rad/s at 100 Hz, heading noise) at 0.03 Hz: a chord at that weight
// cuts through the sphere (its length fell to 0.07 and the start was 3.14 rad off the turn
// somewhere, a basin the solve did not leave: its "optimum" was 3.14 rad off too). The start is
// now the chord at a softer weight (0.69 rad off at worst, near the ends), and the solve from it
// reaches the optimum, within 1e-3 rad of the turn itself.
TEST(ChordalStartTest, ALongTurnAtAStiffWeightStartsFromASofterChord) {
  Curve truth;
  const Curve turn = SteadyTurn(2048, 0.01, 0.3, 1, 0.005, 1, &truth);
  const Solved s = Solve(turn, WeightFromCutoff(0.0283, 0.01));
  EXPECT_LT(MaxAngle(s.start, truth.orientation), 1.0);
  EXPECT_LT(MaxAngle(s.optimum, truth.orientation), 1e-3);
}

}  // namespace
}  // namespace posefair::testing
