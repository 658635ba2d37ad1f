// Pinned frames (TrackView::pinned): held exactly, the rest the constrained optimum of eq. (22)
// and (23) against the naive reference objective, in every mode, and refused when unobserved.
#include <cmath>
#include <vector>

#include "core/batch/smoother.h"
#include "gtest/gtest.h"
#include "tests/support/reference_objective.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

// Frames 0, 40-45 and 199 pinned.
std::vector<uint8_t> SomePinned(size_t n) {
  std::vector<uint8_t> pinned(n, 0);
  pinned[0] = pinned[n - 1] = 1;
  for (size_t k = 40; k <= 45; ++k) pinned[k] = 1;
  return pinned;
}

Curve SmoothPinned(const Curve& in, const std::vector<uint8_t>& pinned, const SmoothingOptions& o,
                   TrackSummary* summary = nullptr) {
  Curve out = in;
  TrackView view = in.view();
  view.pinned = pinned;
  absl::StatusOr<TrackSummary> s =
      SmoothTrack(view, o, TrackOutput{absl::MakeSpan(out.position), absl::MakeSpan(out.orientation)});
  EXPECT_TRUE(s.ok()) << s.status();
  if (s.ok() && summary != nullptr) *summary = *s;
  return out;
}

// The reference gradient with the pinned frames' components zeroed: what must vanish at the
// constrained optimum.
double FreeGradientNorm(std::vector<double> g, const std::vector<uint8_t>& pinned) {
  for (size_t k = 0; k < pinned.size(); ++k) {
    if (pinned[k]) g[3 * k] = g[3 * k + 1] = g[3 * k + 2] = 0;
  }
  return NormOf(g);
}

void ExpectPinnedHeld(const Curve& in, const Curve& out, const std::vector<uint8_t>& pinned) {
  for (size_t k = 0; k < pinned.size(); ++k) {
    if (!pinned[k]) continue;
    for (int d = 0; d < 3; ++d) EXPECT_EQ(out.position[3 * k + d], in.position[3 * k + d]) << k;
    const Quat a = LoadQuat(&in.orientation[4 * k]), b = LoadQuat(&out.orientation[4 * k]);
    EXPECT_NEAR(std::abs(a.dot(b)), 1.0, 1e-15) << "frame " << k;
  }
}

TEST(PinnedFramesTest, NamedCutoffsHoldThePinsAndAreOptimalElsewhere) {
  Curve in = SyntheticCurve(200, 0.01);
  AddNoise(in, 11, 0.003, 0.02);
  const std::vector<uint8_t> pinned = SomePinned(in.frames());
  SmoothingOptions o;
  o.position_cutoff_hz = 4;
  o.orientation_cutoff_hz = 4;
  TrackSummary s;
  const Curve out = SmoothPinned(in, pinned, o, &s);
  ExpectPinnedHeld(in, out, pinned);
  const double alpha = s.position.smoothing_weight, beta = s.orientation.smoothing_weight;
  const double gp = FreeGradientNorm(FiniteDifferencePositionGradient(in, out.position, alpha), pinned);
  const double go =
      FreeGradientNorm(FiniteDifferenceOrientationGradient(in, out.orientation, beta), pinned);
  const double gp0 =
      NormOf(FiniteDifferencePositionGradient(in, in.position, alpha));
  const double go0 = NormOf(FiniteDifferenceOrientationGradient(in, in.orientation, beta));
  std::printf("free gradient: position %.3g (start %.3g), orientation %.3g (start %.3g)\n", gp,
              gp0, go, go0);
  EXPECT_LT(gp, 1e-6 * gp0);
  EXPECT_LT(go, 1e-5 * go0);
  // Pinning costs objective: the unpinned optimum is lower, and differs near the pins.
  const Curve free = Smooth(in, o);
  EXPECT_LT(ReferencePositionObjective(in, free.position, alpha),
            ReferencePositionObjective(in, out.position, alpha));
  EXPECT_GT(std::abs(free.position[3 * 42] - out.position[3 * 42]), 1e-6);
}

TEST(PinnedFramesTest, DefaultModeAndGradientDescentHoldThePins) {
  Curve in = SyntheticCurve(300, 0.01);
  AddNoise(in, 12, 0.003, 0.02);
  in.position[3 * 150] += 0.2;  // a glitch next to a pin: the robust loss must not move the pin
  std::vector<uint8_t> pinned(in.frames(), 0);
  pinned[149] = pinned[151] = pinned[299] = 1;
  TrackSummary s;
  ExpectPinnedHeld(in, SmoothPinned(in, pinned, SmoothingOptions(), &s), pinned);
  EXPECT_EQ(s.position.weight_choice, WeightChoice::kAutomatic);
  // The paper's descent holds them too (a few iterations suffice to see it).
  SmoothingOptions gd;
  gd.method = Method::kGradientDescent;
  gd.position_cutoff_hz = gd.orientation_cutoff_hz = 3;
  gd.max_iterations = 50;
  ExpectPinnedHeld(in, SmoothPinned(in, pinned, gd), pinned);
}

TEST(PinnedFramesTest, RepeatedInstantTakesItsPinnedFrame) {
  Curve in = SyntheticCurve(50, 0.01);
  in.time[21] = in.time[20];  // frames 20 and 21 are one instant
  std::vector<uint8_t> pinned(in.frames(), 0);
  pinned[21] = 1;
  SmoothingOptions o;
  o.position_cutoff_hz = 2;
  o.orientation_cutoff_hz = 2;
  const Curve out = SmoothPinned(in, pinned, o);
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(out.position[63 + d], in.position[63 + d]);
    EXPECT_EQ(out.position[60 + d], in.position[63 + d]);  // one instant, one value
  }
}

TEST(PinnedFramesTest, PinnedMissingFrameAndWrongLengthAreRefused) {
  Curve in = SyntheticCurve(20, 0.01);
  in.weight.assign(20, 1.0);
  in.weight[7] = 0;
  std::vector<uint8_t> pinned(20, 0);
  pinned[7] = 1;
  Curve out = in;
  TrackView view = in.view();
  view.pinned = pinned;
  const TrackOutput o{absl::MakeSpan(out.position), absl::MakeSpan(out.orientation)};
  absl::StatusOr<TrackSummary> s = SmoothTrack(view, SmoothingOptions(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("frame 7, field pinned"), std::string::npos) << s.status();
  pinned.resize(19);
  view.pinned = pinned;
  s = SmoothTrack(view, SmoothingOptions(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("field pinned"), std::string::npos) << s.status();
}

}  // namespace
}  // namespace posefair::testing
