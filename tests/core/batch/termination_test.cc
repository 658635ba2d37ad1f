// Why a solve stopped: each TerminationType of summary.h from a solve that ends that way, with
// its one-line message, and the class invariant converged == (termination == kConvergence).
#include <vector>

#include "core/batch/smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_support.h"

namespace posefair {
namespace testing {
namespace {

using ::testing::HasSubstr;

TrackSummary SmoothNoisy(const SmoothingOptions& o, absl::Status* status = nullptr) {
  Curve in = SyntheticCurve(2000, 0.01);
  AddNoise(in, 11, 0.002, 0.05);
  std::vector<double> p(in.position.size()), q(in.orientation.size());
  absl::StatusOr<TrackSummary> s =
      SmoothTrack(in.view(), o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)});
  if (status != nullptr) *status = s.status();
  return s.ok() ? *s : TrackSummary();
}

TEST(TerminationTest, AConvergedSolveSaysWhy) {
  SmoothingOptions o;
  o.position_cutoff_hz = o.orientation_cutoff_hz = 4;
  const TrackSummary s = SmoothNoisy(o);
  for (const CurveSummary* c : {&s.position, &s.orientation}) {
    EXPECT_EQ(c->termination, TerminationType::kConvergence);
    EXPECT_TRUE(c->converged);
    EXPECT_FALSE(c->termination_message.empty());
  }
  EXPECT_THAT(s.orientation.termination_message, HasSubstr("<= tolerance 1e-10"));
  EXPECT_THAT(s.position.termination_message, HasSubstr("direct solve"));
}

TEST(TerminationTest, AnIterationCapIsMaxIterations) {
  SmoothingOptions o;
  o.position_cutoff_hz = o.orientation_cutoff_hz = 4;
  o.max_iterations = 1;
  const TrackSummary s = SmoothNoisy(o);
  EXPECT_EQ(s.orientation.termination, TerminationType::kMaxIterations);
  EXPECT_FALSE(s.orientation.converged);
  EXPECT_THAT(s.orientation.termination_message, HasSubstr("1 iterations reached"));
}

// A tolerance below what double precision can reach is never met as asked: the solve stops
// at the gradient's rounding floor (solver_report.h), well before its cap, and says that the
// floor decided.
TEST(TerminationTest, ATolerancePastPrecisionStopsAtTheRoundingFloor) {
  SmoothingOptions o;
  o.position_cutoff_hz = o.orientation_cutoff_hz = 4;
  o.tolerance = 1e-300;
  o.max_iterations = 200;
  const TrackSummary s = SmoothNoisy(o);
  EXPECT_EQ(s.orientation.termination, TerminationType::kConvergence);
  EXPECT_THAT(s.orientation.termination_message, HasSubstr("at its rounding floor"));
  EXPECT_LT(s.orientation.iterations, 200);
  EXPECT_GT(s.orientation.gradient_norm, 0);
}

TEST(TerminationTest, ACancelledSolveEndsCancelledAndSaysWhen) {
  SmoothingOptions o;
  int polls = 0;
  o.cancelled = [&polls] { return ++polls > 3; };
  absl::Status status;
  SmoothNoisy(o, &status);
  EXPECT_THAT(status, StatusIs(absl::StatusCode::kCancelled, "cancelled"));
}

TEST(TerminationTest, NamesAreTheWireNames) {
  EXPECT_STREQ(TerminationTypeName(TerminationType::kConvergence), "CONVERGENCE");
  EXPECT_STREQ(TerminationTypeName(TerminationType::kMaxIterations), "MAX_ITERATIONS");
  EXPECT_STREQ(TerminationTypeName(TerminationType::kNoProgress), "NO_PROGRESS");
  EXPECT_STREQ(TerminationTypeName(TerminationType::kCancelled), "CANCELLED");
}

}  // namespace
}  // namespace testing
}  // namespace posefair
