// Finite but extreme inputs and options: every call returns finite output or a precise
// INVALID_ARGUMENT (or FAILED_PRECONDITION) naming the frame, field or option; never OK with a
// non-finite number. Batch here, streams in live/fixed_lag_smoother_test.cc.
#include <cmath>
#include <limits>
#include <vector>

#include "core/batch/smoother.h"
#include "core/live/fixed_lag_smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;

// Smooths `in`; OK only with every output value finite (the property under test).
absl::Status SmoothChecked(const Curve& in, const SmoothingOptions& o) {
  std::vector<double> p(in.position.size()), q(in.orientation.size());
  const absl::StatusOr<TrackSummary> s =
      SmoothTrack(in.view(), o, TrackOutput{absl::MakeSpan(p), absl::MakeSpan(q)});
  if (!s.ok()) return s.status();
  for (double v : p) EXPECT_TRUE(std::isfinite(v));
  for (double v : q) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(std::isfinite(s->position.objective) && std::isfinite(s->orientation.objective));
  return absl::OkStatus();
}

Curve Noisy(int n = 500) {
  Curve in = SyntheticCurve(n, 0.01);
  AddNoise(in, 5, 0.002, 0.01);
  return in;
}

TEST(ExtremeValuesTest, AHugePositionIsRefusedNamingItsFrame) {
  Curve in = Noisy();
  in.position[3 * 17 + 1] = 1.7e308;
  EXPECT_THAT(SmoothChecked(in, SmoothingOptions()),
              StatusIs(absl::StatusCode::kInvalidArgument, "frame 17, field position"));
  in.position[3 * 17 + 1] = 1e155;  // a glitch in the default mode
  EXPECT_THAT(SmoothChecked(in, SmoothingOptions()),
              StatusIs(absl::StatusCode::kInvalidArgument, "beyond 1e+100"));
}

TEST(ExtremeValuesTest, LargeButAllowedMagnitudesStayFinite) {
  for (double offset : {1e7, 1e30, 1e90}) {
    Curve in = Noisy();
    for (size_t k = 0; k < in.frames(); ++k) in.position[3 * k] += offset;
    in.position[3 * 100] += offset * 1e-3;  // a glitch at that scale
    for (const bool named : {false, true}) {
      SmoothingOptions o;
      if (named) o.position_cutoff_hz = 4;
      const absl::Status s = SmoothChecked(in, o);
      EXPECT_TRUE(s.ok() || s.code() == absl::StatusCode::kFailedPrecondition) << s;
    }
  }
}

TEST(ExtremeValuesTest, StrengthsBeyondDoublePrecisionAreRefusedNamingTheOption) {
  const Curve in = Noisy();
  SmoothingOptions o;
  o.alpha = o.beta = 1e100;
  EXPECT_THAT(SmoothChecked(in, o),
              StatusIs(absl::StatusCode::kInvalidArgument, "option alpha: smoothing weight 1e+100"));
  o = SmoothingOptions();
  o.position_cutoff_hz = 1e-8;
  EXPECT_THAT(SmoothChecked(in, o),
              StatusIs(absl::StatusCode::kInvalidArgument, "option position_cutoff_hz"));
  o = SmoothingOptions();
  o.orientation_cutoff_hz = 0.001;
  EXPECT_THAT(SmoothChecked(in, o), StatusIs(absl::StatusCode::kInvalidArgument,
                                             "the lowest cutoff here is"));
}

TEST(ExtremeValuesTest, ALowLegalCutoffOnARealFileIsRefusedWithTheLowestThatWorks) {
  const Curve in = FreiburgXyz();
  SmoothingOptions o;
  o.position_cutoff_hz = 0.001;
  const absl::Status s = SmoothChecked(in, o);
  EXPECT_THAT(s, StatusIs(absl::StatusCode::kInvalidArgument, "option position_cutoff_hz"));
  // The cutoff the message names is accepted and solves.
  const std::string m(s.message());
  const size_t at = m.find("lowest cutoff here is ");
  ASSERT_NE(at, std::string::npos) << m;
  o.position_cutoff_hz = 1.01 * std::stod(m.substr(at + 22));
  EXPECT_THAT(SmoothChecked(in, o), IsOk());
}

TEST(ExtremeValuesTest, TinyWeightsAreTooStrongAWeightNotANaN) {
  Curve in = Noisy();
  in.weight.assign(in.frames(), 5e-324);
  EXPECT_THAT(SmoothChecked(in, SmoothingOptions()),
              StatusIs(absl::StatusCode::kInvalidArgument, "mean frame weight"));
  SmoothingOptions o;
  o.position_cutoff_hz = o.orientation_cutoff_hz = 4;
  EXPECT_THAT(SmoothChecked(in, o),
              StatusIs(absl::StatusCode::kInvalidArgument, "option position_cutoff_hz"));
  // One tiny weight among ordinary ones is an ordinary, nearly missing frame.
  in.weight.assign(in.frames(), 1.0);
  in.weight[10] = 5e-324;
  EXPECT_THAT(SmoothChecked(in, o), IsOk());
}

// A sweep over magnitudes, steps and strengths: OK means finite, else a named error.
TEST(ExtremeValuesTest, NeverOkWithANonFiniteNumber) {
  for (double scale : {1e-300, 1e-20, 1.0, 1e50, 1e99}) {
    for (double h : {1e-9, 1e-3, 10.0}) {
      for (double strength : {1e-6, 1.0, 1e6, 1e11}) {
        Curve in = SyntheticCurve(200, h);
        AddNoise(in, 9, 0.002, 0.01);
        for (double& v : in.position) v *= scale;
        SmoothingOptions o;
        o.alpha = o.beta = strength * h * h * h * h;
        const absl::Status s = SmoothChecked(in, o);
        if (!s.ok()) {
          EXPECT_THAT(std::string(s.message()), AnyOf(HasSubstr("frame"), HasSubstr("option")))
              << "scale " << scale << " h " << h << " strength " << strength;
        }
      }
    }
  }
}

TEST(ExtremeValuesTest, AStreamRefusesAHugeFrameAndStaysFiniteWhenItIsMissing) {
  for (const bool as_missing : {false, true}) {
    FixedLagOptions o;
    o.smoothing.position_cutoff_hz = 4;
    o.invalid_as_missing = as_missing;
    absl::StatusOr<std::unique_ptr<FixedLagSmoother>> s =
        FixedLagSmoother::Create(StreamLayout{true, false}, o);
    ASSERT_THAT(s, IsOk());
    std::vector<StreamFrame> out;
    for (int k = 0; k < 300; ++k) {
      StreamFrame f;
      f.time = 0.01 * k;
      f.position = {std::sin(f.time), 0, 0};
      if (k == 50) f.position[0] = 1.7e308;
      const absl::Status pushed = (*s)->Push(f, out);
      if (k == 50 && !as_missing) {
        EXPECT_THAT(pushed, StatusIs(absl::StatusCode::kInvalidArgument, "field position"));
      } else {
        ASSERT_THAT(pushed, IsOk());
      }
    }
    ASSERT_THAT((*s)->Flush(out), IsOk());
    EXPECT_EQ(out.size(), as_missing ? 300u : 299u);
    for (const StreamFrame& f : out) EXPECT_TRUE(std::isfinite(f.position[0])) << f.time;
  }
}

TEST(ExtremeValuesTest, AStreamRefusesAStrengthBeyondDoublePrecision) {
  FixedLagOptions o;
  o.smoothing.alpha = 1e100;
  absl::StatusOr<std::unique_ptr<FixedLagSmoother>> s =
      FixedLagSmoother::Create(StreamLayout{true, false}, o);
  ASSERT_THAT(s, IsOk());
  std::vector<StreamFrame> out;
  absl::Status last;
  for (int k = 0; k < 20 && last.ok(); ++k) {
    StreamFrame f;
    f.time = 0.01 * k;
    last = (*s)->Push(f, out);
  }
  EXPECT_THAT(last, StatusIs(absl::StatusCode::kInvalidArgument, "option alpha"));
}

}  // namespace
}  // namespace posefair::testing
