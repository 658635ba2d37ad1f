// The recursive orientation estimate against the naive reference: at every arrival, every
// instant within half a second of the newest is within 1e-6 rad of a batch Gauss-Newton solve
// of all frames so far.
#include "core/live/internal/orientation_recursion.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/numerics/cutoff.h"
#include "gtest/gtest.h"
#include "tests/core/live/recursion_cases.h"

namespace posefair::testing {
namespace {

constexpr double kStep = 1.0 / 128;
constexpr int64_t kDepth = 64;  // 0.5 s at 128 Hz

// Hands frame k of f to r, opening its instant if it is the first at its time.
void Feed(const Curve& f, size_t k, OrientationRecursion& r, std::vector<size_t>& instant_frame) {
  if (k == 0 || f.time[k] > f.time[k - 1]) {
    r.AddInstant(f.time[k]);
    instant_frame.push_back(k);
  }
  r.AddFrame(f.weight[k], {f.orientation[4 * k], f.orientation[4 * k + 1],
                           f.orientation[4 * k + 2], f.orientation[4 * k + 3]});
}

void CheckAgainstBatch(const RecursionCase& c, double cutoff_hz, double* worst_out) {
  const double beta = WeightFromCutoff(cutoff_hz, kStep);
  const RelinearizationRule rule = RelinearizationRuleFor(beta, kStep);
  const int64_t settle = rule.settle_instants;
  OrientationRecursion r(beta, rule);
  std::vector<size_t> instant_frame;
  const Curve& f = c.curve;
  double worst = 0;
  int solved = 0;
  for (size_t k = 0; k < f.frames(); ++k) {
    Feed(f, k, r, instant_frame);
    if (k + 1 < f.frames() && f.time[k + 1] == f.time[k]) continue;
    const int64_t n = r.size() - 1;
    const int64_t from = std::max(r.first(), n - kDepth);
    std::vector<double> x(4 * (n + 1 - from));
    if (!r.Solve(from, absl::MakeSpan(x))) continue;
    ++solved;
    const Curve batch = BatchOfFramesSoFar(f, k + 1, 0, beta);
    for (int64_t j = from; j <= n; ++j) {
      const double e = AngleBetween(LoadQuat(&x[4 * (j - from)]), batch.q(instant_frame[j]));
      worst = std::max(worst, e);
      ASSERT_LE(e, 1e-6) << c.name << ", " << cutoff_hz << " Hz: instant " << j << " of " << n
                         << " (lag " << (n - j) << ")";
    }
    r.Retain(n - kDepth);
  }
  EXPECT_GT(solved, static_cast<int>(f.frames()) / 2) << c.name;
  if (f.frames() > 2 * static_cast<size_t>(settle + kDepth)) {
    EXPECT_GT(r.first(), 0) << "rows were never dropped";
  }
  *worst_out = std::max(*worst_out, worst);
}

TEST(OrientationRecursionTest, EqualsTheBatchSolveOfEveryFrameSoFar) {
  double worst = 0;
  ForEachRecursionCase([&worst](const RecursionCase& c, double cutoff) {
    CheckAgainstBatch(c, cutoff, &worst);
  });
  std::printf("worst angle from the batch optimum: %.3g rad\n", worst);
}

// A strong weight at a high rate: at 1 Hz and 1 kHz the smoother averages ~1000 instants, and
// the d^2 error each unrelinearised delta leaves adds up over them (a fixed 2e-4 rad threshold
// left 1.2e-6 rad at a 0.1 s lag and 3e-6 at the newest instant here). Checked at the emitted
// instant and the newest one, every 25th arrival from 1.5 s on.
TEST(OrientationRecursionTest, AStrongWeightAtAHighRateEqualsTheBatchSolve) {
  constexpr double kHighRateStep = 1e-3;
  constexpr int64_t kLag = 100;
  Curve f = SyntheticCurve(4000, kHighRateStep, /*position=*/false);
  AddNoise(f, 7, 0, 0.5 / 57.29577951308232);
  f.weight.assign(f.frames(), 1.0);
  const double beta = WeightFromCutoff(1.0, kHighRateStep);
  OrientationRecursion r(beta, RelinearizationRuleFor(beta, kHighRateStep));
  std::vector<size_t> instant_frame;
  double worst = 0;
  for (size_t k = 0; k < f.frames(); ++k) {
    Feed(f, k, r, instant_frame);
    const int64_t n = r.size() - 1, from = std::max(r.first(), n - kLag);
    std::vector<double> x(4 * (n + 1 - from));
    // The first instants' matrices are singular to rounding at this weight; their rows are
    // damped, so every arrival has its optimum.
    ASSERT_TRUE(r.Solve(from, absl::MakeSpan(x))) << "arrival " << k;
    r.Retain(from);
    if (k < 1500 || k % 25 != 0) continue;
    const Curve batch = BatchOfFramesSoFar(f, k + 1, 0, beta);
    for (int64_t j : {from, n}) {
      const double e = AngleBetween(LoadQuat(&x[4 * (j - from)]), batch.q(instant_frame[j]));
      worst = std::max(worst, e);
      ASSERT_LE(e, 1e-6) << "arrival " << k << ", lag " << (n - j);
    }
  }
  std::printf("worst angle from the batch optimum: %.3g rad\n", worst);
}

// A rebuild: the whole history fed at once, no solve in between, then solves as frames go on
// arriving. Started at the batch optimum (StartAtOptimum), the first solve takes fewer
// relinearisation passes than from the data, and every solve is within 1e-6 rad of the batch
// optimum. (From the data the instants older than the settle depth keep their rough
// linearisation for good: up to 1.7e-3 rad off at 4 Hz, 3e-5 at 12 Hz.)
TEST(OrientationRecursionTest, AHistoryStartedAtTheOptimumSolvesInFewerPasses) {
  ForEachRecursionCase([](const RecursionCase& c, double cutoff_hz) {
    const double beta = WeightFromCutoff(cutoff_hz, kStep);
    const Curve& f = c.curve;
    const size_t fed = f.frames() / 2;
    int passes[2] = {0, 0};
    double worst[2] = {0, 0};
    for (bool at_optimum : {false, true}) {
      OrientationRecursion r(beta, RelinearizationRuleFor(beta, kStep));
      std::vector<size_t> instant_frame;
      for (size_t k = 0; k < f.frames(); ++k) {
        Feed(f, k, r, instant_frame);
        if (k + 1 < fed || (k + 1 < f.frames() && f.time[k + 1] == f.time[k])) continue;
        if (k + 1 == fed && at_optimum) r.StartAtOptimum();
        const int64_t n = r.size() - 1, from = std::max(r.first(), n - kDepth);
        std::vector<double> x(4 * (n + 1 - from));
        if (!r.Solve(from, absl::MakeSpan(x))) continue;
        if (k + 1 == fed) passes[at_optimum] = r.last_passes();
        if (k % 16 != 0 && k + 1 != fed) continue;  // the batch reference is the slow part
        const Curve batch = BatchOfFramesSoFar(f, k + 1, 0, beta);
        for (int64_t j = from; j <= n; ++j) {
          worst[at_optimum] = std::max(
              worst[at_optimum],
              AngleBetween(LoadQuat(&x[4 * (j - from)]), batch.q(instant_frame[j])));
        }
      }
    }
    const std::string name = absl::StrCat(c.name, ", ", cutoff_hz, " Hz");
    EXPECT_LT(passes[1], passes[0]) << name;
    EXPECT_LE(worst[1], 1e-6) << name << " (from the data: " << worst[0] << ")";
  });
}

}  // namespace
}  // namespace posefair::testing
