// GCV against dense algebra: the selected-inverse trace is the hat matrix's, the score is
// N RSS / (N - T)^2, and the search finds the minimum over a fine grid; on noisy data the
// chosen weight's error is close to the best weight's.
#include "core/batch/internal/cross_validation.h"

#include <atomic>
#include <cmath>
#include <functional>
#include <random>
#include <thread>
#include <vector>

#include "Eigen/Dense"
#include "core/numerics/internal/energy_band.h"
#include "gtest/gtest.h"

namespace posefair {
namespace {

// Dense W + lambda D2^T D2 over the timeline (one frame per instant).
Eigen::MatrixXd DenseSystem(const Timeline& tl, const std::vector<double>& w, double lambda) {
  const int m = static_cast<int>(tl.size());
  Eigen::MatrixXd d2 = Eigen::MatrixXd::Zero(m - 2, m);
  for (int i = 1; i + 1 < m; ++i) {
    const SecondDifference s = tl.Difference(i);
    d2(i - 1, i - 1) = s.a;
    d2(i - 1, i) = s.b;
    d2(i - 1, i + 1) = s.c;
  }
  Eigen::MatrixXd a = lambda * d2.transpose() * d2;
  for (int j = 0; j < m; ++j) a(j, j) += w[j];
  return a;
}

struct Data {
  std::vector<double> time, y, weight, truth;
};

// A smooth 3-D signal at jittered steps with Gaussian noise; a few frames weight 0, others 2.
Data NoisySignal(int m, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(0.008, 0.012);
  std::normal_distribution<double> n(0, noise);
  Data d;
  double t = 0;
  for (int k = 0; k < m; ++k) {
    d.time.push_back(t);
    t += jitter(rng);
    for (int a = 0; a < 3; ++a) {
      const double v = std::sin((a + 1) * 1.3 * d.time.back()) + 0.3 * std::cos(5.0 * d.time.back());
      d.truth.push_back(v);
      d.y.push_back(v + n(rng));
    }
    d.weight.push_back(k % 17 == 5 ? 0.0 : (k % 7 == 0 ? 2.0 : 1.0));
  }
  return d;
}

TEST(CrossValidationTest, TraceRssAndScoreMatchDenseAlgebra) {
  const Data d = NoisySignal(60, 0.01, 1);
  const Timeline tl(d.time);
  std::vector<double> offset(3 * 60);
  for (size_t i = 0; i < offset.size(); ++i) offset[i] = 0.01 * std::sin(0.3 * i);
  for (double lambda : {1e-7, 1e-5, 1e-3}) {
    for (bool with_offset : {false, true}) {
      const LinearSmoothing p{&tl, d.y, d.weight, with_offset ? absl::MakeConstSpan(offset)
                                                              : absl::Span<const double>()};
      absl::StatusOr<GcvPoint> g = EvaluateGcv(p, lambda);
      ASSERT_TRUE(g.ok()) << g.status();
      const Eigen::MatrixXd a = DenseSystem(tl, d.weight, lambda);
      const Eigen::MatrixXd inv = a.inverse();
      const Eigen::MatrixXd hat = inv * Eigen::VectorXd::Map(d.weight.data(), 60).asDiagonal();
      EXPECT_NEAR(g->trace, 3 * hat.trace(), 1e-8 * hat.trace());
      double rss = 0, observations = 0;
      for (int axis = 0; axis < 3; ++axis) {
        Eigen::VectorXd rhs(60), y(60);
        for (int j = 0; j < 60; ++j) {
          y[j] = d.y[3 * j + axis];
          rhs[j] = d.weight[j] * y[j] - (with_offset ? lambda * offset[3 * j + axis] : 0.0);
        }
        const Eigen::VectorXd f = inv * rhs;
        for (int j = 0; j < 60; ++j) {
          rss += d.weight[j] * (y[j] - f[j]) * (y[j] - f[j]);
          observations += d.weight[j] > 0;
        }
      }
      EXPECT_NEAR(g->rss, rss, 1e-9 * rss);
      EXPECT_EQ(g->observations, observations);
      const double dof = observations - g->trace;
      EXPECT_NEAR(g->score, observations * rss / (dof * dof), 1e-9 * g->score);
    }
  }
}

TEST(CrossValidationTest, SearchFindsTheMinimumOfAFineGrid) {
  const Data d = NoisySignal(400, 0.02, 2);
  const Timeline tl(d.time);
  const LinearSmoothing p{&tl, d.y, d.weight, {}};
  GcvSearch search;
  search.lambda_min = 1e-10;
  search.lambda_max = 1e-1;
  absl::StatusOr<GcvPoint> best = MinimiseGcv(p, search);
  ASSERT_TRUE(best.ok()) << best.status();
  double fine_best = 1e300;
  for (int i = 0; i <= 400; ++i) {
    const double lambda = 1e-10 * std::pow(1e9, i / 400.0);
    fine_best = std::min(fine_best, EvaluateGcv(p, lambda)->score);
  }
  EXPECT_LE(best->score, fine_best * (1 + 1e-4));
  EXPECT_GT(best->lambda, search.lambda_min);
  EXPECT_LT(best->lambda, search.lambda_max);
}

// What GCV is for: without the truth, its weight's error is close to the best possible one's.
TEST(CrossValidationTest, ChosenWeightIsNearlyAsGoodAsTheBestInHindsight) {
  for (unsigned seed : {3u, 4u, 5u}) {
    const Data d = NoisySignal(800, 0.02, seed);
    const Timeline tl(d.time);
    const LinearSmoothing p{&tl, d.y, d.weight, {}};
    auto error_at = [&](double lambda) {
      std::vector<double> f(3 * 800);
      for (int j = 0; j < 3 * 800; ++j) f[j] = d.weight[j / 3] * d.y[j];
      FactorEnergyBand(tl, d.weight, lambda)->Solve<3>(f.data(), 3);
      double e = 0;
      for (int j = 0; j < 3 * 800; ++j) e += std::pow(f[j] - d.truth[j], 2);
      return e;
    };
    GcvSearch search;
    search.lambda_min = 1e-10;
    search.lambda_max = 1e-1;
    const double chosen = MinimiseGcv(p, search)->lambda;
    double oracle = 1e300;
    for (int i = 0; i <= 45; ++i) oracle = std::min(oracle, error_at(1e-10 * std::pow(1e9, i / 45.0)));
    EXPECT_LT(error_at(chosen), 1.3 * oracle) << seed;
  }
}

// With run_jobs on a problem of kParallelGridInstants instants, the grid and the first
// refinement pair go to two jobs at once (each on a thread here), and the choice is the
// sequential one bit for bit; below that size the search stays on the calling thread.
TEST(CrossValidationTest, TheGridInTwoJobsChoosesTheSame) {
  for (const int m : {static_cast<int>(kParallelGridInstants), 300}) {
    const Data d = NoisySignal(m, 0.02, 9);
    const Timeline tl(d.time);
    const LinearSmoothing p{&tl, d.y, d.weight, {}};
    GcvSearch search;
    search.lambda_min = 1e-10;
    search.lambda_max = 1e-1;
    const absl::StatusOr<GcvPoint> alone = MinimiseGcv(p, search);
    std::atomic<int> calls{0};
    search.run_jobs = [&calls](std::vector<std::function<void()>> jobs) {
      ++calls;
      ASSERT_EQ(jobs.size(), 2u);
      std::thread other(jobs[1]);
      jobs[0]();
      other.join();
    };
    const absl::StatusOr<GcvPoint> together = MinimiseGcv(p, search);
    ASSERT_TRUE(alone.ok() && together.ok()) << alone.status() << together.status();
    EXPECT_EQ(calls, m >= kParallelGridInstants ? 2 : 0) << m;  // the grid, the first pair
    EXPECT_EQ(together->lambda, alone->lambda);
    EXPECT_EQ(together->score, alone->score);
    EXPECT_EQ(together->trace, alone->trace);
    EXPECT_EQ(together->rss, alone->rss);
  }
}

TEST(CrossValidationTest, RefusesAnEmptyRange) {
  const Data d = NoisySignal(20, 0.01, 6);
  const Timeline tl(d.time);
  GcvSearch search;  // lambda_min = 0
  EXPECT_EQ(MinimiseGcv({&tl, d.y, d.weight, {}}, search).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace posefair
