// The recursive position estimate against the naive reference: at every arrival, every instant
// within half a second of the newest equals a batch solve of all frames so far to 1e-9 m.
#include "core/live/internal/position_recursion.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/numerics/cutoff.h"
#include "gtest/gtest.h"
#include "tests/core/live/recursion_cases.h"

namespace posefair::testing {
namespace {

constexpr double kStep = 1.0 / 128;
constexpr int64_t kDepth = 64;  // 0.5 s at 128 Hz: lags 0 to 0.5 s

// Feeds c frame by frame; after each arrival checks instants [newest - kDepth, newest].
void CheckAgainstBatch(const RecursionCase& c, double cutoff_hz, double* worst_out) {
  const double alpha = WeightFromCutoff(cutoff_hz, kStep);
  PositionRecursion r(alpha);
  std::vector<size_t> instant_frame;  // first frame of each instant
  const Curve& f = c.curve;
  double worst = 0;
  int solved = 0;
  for (size_t k = 0; k < f.frames(); ++k) {
    if (k == 0 || f.time[k] > f.time[k - 1]) {
      r.AddInstant(f.time[k]);
      instant_frame.push_back(k);
    }
    r.AddFrame(f.weight[k], {f.position[3 * k], f.position[3 * k + 1], f.position[3 * k + 2]});
    if (k + 1 < f.frames() && f.time[k + 1] == f.time[k]) continue;  // same arrival
    const int64_t n = r.size() - 1;
    const int64_t from = std::max(r.first(), n - kDepth);
    std::vector<double> x(3 * (n + 1 - from));
    if (!r.Solve(from, absl::MakeSpan(x))) {
      EXPECT_LT(r.observed(), 2) << c.name << " at frame " << k;
      continue;
    }
    ++solved;
    const Curve batch = BatchOfFramesSoFar(f, k + 1, alpha, 0);
    for (int64_t j = from; j <= n; ++j) {
      const size_t frame = instant_frame[j];
      for (int d = 0; d < 3; ++d) {
        const double e = std::abs(x[3 * (j - from) + d] - batch.position[3 * frame + d]);
        worst = std::max(worst, e);
        ASSERT_LE(e, 1e-9) << c.name << ", " << cutoff_hz << " Hz: instant " << j << " of "
                           << n << " (lag " << (n - j) << "), axis " << d;
      }
    }
    r.Retain(n - kDepth);
  }
  EXPECT_GT(solved, static_cast<int>(f.frames()) / 2) << c.name;
  EXPECT_GT(r.first(), 0) << "rows were never dropped";
  *worst_out = std::max(*worst_out, worst);
}

TEST(PositionRecursionTest, EqualsTheBatchSolveOfEveryFrameSoFar) {
  double worst = 0;
  ForEachRecursionCase([&worst](const RecursionCase& c, double cutoff) {
    CheckAgainstBatch(c, cutoff, &worst);
  });
  std::printf("worst distance from the batch optimum: %.3g m\n", worst);
}

TEST(PositionRecursionTest, NoOptimumBeforeTwoObservedInstants) {
  PositionRecursion r(1e-4);
  std::vector<double> x(3 * 3);
  r.AddInstant(0);
  r.AddFrame(0, {5, 5, 5});
  EXPECT_FALSE(r.Solve(0, absl::MakeSpan(x).subspan(0, 3)));
  r.AddInstant(0.01);
  r.AddFrame(1, {1, 2, 3});
  EXPECT_FALSE(r.Solve(0, absl::MakeSpan(x).subspan(0, 6)));
  r.AddInstant(0.02);
  r.AddFrame(1, {1, 2, 3});
  ASSERT_TRUE(r.Solve(0, absl::MakeSpan(x)));
  // Two equal observations and a missing first instant: the straight line through them.
  for (double v : x) EXPECT_TRUE(std::isfinite(v));
  EXPECT_NEAR(x[0], 1, 1e-12);
  EXPECT_NEAR(x[8], 3, 1e-12);
}

}  // namespace
}  // namespace posefair::testing
