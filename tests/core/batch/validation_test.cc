// Every input rule: InvalidArgument naming the frame index and the field, and never a crash.
#include "core/batch/internal/validation.h"

#include <cmath>
#include <limits>

#include "core/batch/smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

Curve Good(int n = 10) { return SyntheticCurve(n, 0.01); }

absl::Status SmoothStatus(const Curve& c, const SmoothingOptions& o = {}) {
  std::vector<double> p(c.position.size()), q(c.orientation.size());
  return SmoothTrack(c.view(), o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)}).status();
}

void ExpectInvalid(const absl::Status& s, const std::string& frame, const std::string& field) {
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(std::string(s.message()), AllOf(HasSubstr(frame), HasSubstr(field)));
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(ValidationTest, AcceptsAGoodTrack) { EXPECT_TRUE(SmoothStatus(Good()).ok()); }

TEST(ValidationTest, NonFiniteValues) {
  for (double bad : {kNaN, kInf, -kInf}) {
    Curve c = Good();
    c.position[3 * 4 + 1] = bad;
    ExpectInvalid(SmoothStatus(c), "frame 4", "position");
    c = Good();
    c.orientation[4 * 6 + 2] = bad;
    ExpectInvalid(SmoothStatus(c), "frame 6", "orientation");
    c = Good();
    c.time[3] = bad;
    ExpectInvalid(SmoothStatus(c), "frame 3", "time");
  }
}

TEST(ValidationTest, NonFiniteValuesAreFineWhereTheWeightIsZero) {
  Curve c = Good();
  c.weight.assign(c.frames(), 1.0);
  c.weight[4] = 0;
  c.position[3 * 4] = kNaN;
  c.orientation[4 * 4] = kInf;
  EXPECT_TRUE(SmoothStatus(c).ok());
}

TEST(ValidationTest, Quaternions) {
  Curve c = Good();
  for (int d = 0; d < 4; ++d) c.orientation[4 * 2 + d] = 0;
  ExpectInvalid(SmoothStatus(c), "frame 2", "zero quaternion");
  c = Good();
  for (int d = 0; d < 4; ++d) c.orientation[4 * 5 + d] *= 1.01;
  ExpectInvalid(SmoothStatus(c), "frame 5", "norm");
  // Within 1e-3 the quaternion is renormalised and the output is unit.
  c = Good();
  for (int d = 0; d < 4; ++d) c.orientation[4 * 5 + d] *= 1.0009;
  std::vector<double> p(c.position.size()), q(c.orientation.size());
  ASSERT_TRUE(SmoothTrack(c.view(), {}, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)}).ok());
  for (size_t k = 0; k < c.frames(); ++k) EXPECT_NEAR(LoadQuat(&q[4 * k]).norm(), 1, 1e-15);
}

TEST(ValidationTest, DecreasingTimes) {
  Curve c = Good();
  c.time[7] = c.time[6] - 0.001;
  ExpectInvalid(SmoothStatus(c), "frame 7", "time");
}

TEST(ValidationTest, ArrayLengths) {
  Curve c = Good();
  c.position.pop_back();
  ExpectInvalid(SmoothStatus(c), "29 values", "position");
  c = Good();
  c.orientation.push_back(1);
  ExpectInvalid(SmoothStatus(c), "41 values", "orientation");
  c = Good();
  c.weight.assign(c.frames() - 1, 1.0);
  ExpectInvalid(SmoothStatus(c), "9 values", "weight");
  c = Good();
  c.position.clear();
  c.orientation.clear();
  EXPECT_EQ(SmoothStatus(c).code(), absl::StatusCode::kInvalidArgument);
}

TEST(ValidationTest, Weights) {
  Curve c = Good();
  c.weight.assign(c.frames(), 1.0);
  c.weight[8] = -0.5;
  ExpectInvalid(SmoothStatus(c), "frame 8", "weight");
  c.weight[8] = kNaN;
  ExpectInvalid(SmoothStatus(c), "frame 8", "weight");
  c.weight.assign(c.frames(), 0.0);
  ExpectInvalid(SmoothStatus(c), "weight 0", "weight");
  c.weight[3] = 1;  // one observed instant cannot fix a line through the gaps...
  SmoothingOptions paper;
  paper.alpha = 1e-6;
  paper.beta = 1e-6;
  ExpectInvalid(SmoothStatus(c, paper), "only one instant", "weight");
  // ...so the default mode, which splits at tracking losses, holds its value instead.
  EXPECT_TRUE(SmoothStatus(c).ok());
}

TEST(ValidationTest, Options) {
  SmoothingOptions o;
  o.alpha = -1;
  ExpectInvalid(SmoothStatus(Good(), o), "alpha", ">= 0");
  o = {};
  o.beta = kNaN;
  ExpectInvalid(SmoothStatus(Good(), o), "beta", "finite");
  o = {};
  o.alpha = 1e-6;
  o.position_cutoff_hz = 5;
  ExpectInvalid(SmoothStatus(Good(), o), "alpha", "position_cutoff_hz");
  o = {};
  o.beta = 1e-6;
  o.orientation_cutoff_hz = 5;
  ExpectInvalid(SmoothStatus(Good(), o), "beta", "orientation_cutoff_hz");
  o = {};
  o.position_cutoff_hz = 0;
  ExpectInvalid(SmoothStatus(Good(), o), "position_cutoff_hz", "> 0");
  o = {};
  o.orientation_cutoff_hz = 50;  // Nyquist of a 100 Hz track
  ExpectInvalid(SmoothStatus(Good(), o), "orientation_cutoff_hz", "Nyquist");
  o = {};
  o.tolerance = -1;
  ExpectInvalid(SmoothStatus(Good(), o), "tolerance", ">= 0");
  o = {};
  o.max_iterations = -3;
  ExpectInvalid(SmoothStatus(Good(), o), "max_iterations", ">= 0");
}

TEST(ValidationTest, OutputSizesMustMatch) {
  const Curve c = Good();
  std::vector<double> p(c.position.size() - 3), q(c.orientation.size());
  const absl::Status s =
      SmoothTrack(c.view(), {}, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)}).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace posefair::testing
