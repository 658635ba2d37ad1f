// Live automatic strength on its own: frames taken as missing do not reach the choice, too few
// frames give no choice, and the stream's cancellation and end stop a choice under way.
#include "core/live/internal/live_strength.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

// Observes frames [begin, end) of c (each its own arrival) and polls after each; returns the
// choices that took effect with the frame index they took effect at.
std::vector<std::pair<size_t, LiveChoice>> Feed(LiveStrength& live, const Curve& c, size_t begin,
                                                size_t end, absl::Status* status = nullptr) {
  std::vector<std::pair<size_t, LiveChoice>> effective;
  for (size_t k = begin; k < end; ++k) {
    live.Observe(FrameOf(c, k), c.time[k]);
    absl::StatusOr<std::optional<LiveChoice>> p = live.Poll();
    if (!p.ok()) {
      if (status != nullptr) *status = p.status();
      return effective;
    }
    if (p->has_value()) effective.emplace_back(k, **p);
  }
  return effective;
}

// The frame of c (100 Hz from time 0) at which the first choice starts: 2 s and the stream's
// offset in.
size_t FirstChoiceFrame(const Curve& c) {
  const double start = kLiveTuneFirstSeconds + ChoiceOffset(FrameOf(c, 0));
  size_t k = 0;
  while (c.time[k] - c.time[0] < start - 1e-9) ++k;
  return k;
}

// The offset is the same for the same first frame, within [0, kLiveTuneSpreadSeconds), and
// spreads streams that start with other values over it.
TEST(LiveStrengthTest, ChoicesOfStreamsThatStartTogetherAreSpread) {
  std::vector<double> offsets;
  for (unsigned seed = 0; seed < 64; ++seed) {
    Curve c = SyntheticCurve(2, 0.01);
    AddNoise(c, seed, 0.002, 0.01);
    const double offset = ChoiceOffset(FrameOf(c, 0));
    EXPECT_EQ(offset, ChoiceOffset(FrameOf(c, 0)));
    EXPECT_GE(offset, 0);
    EXPECT_LT(offset, kLiveTuneSpreadSeconds);
    offsets.push_back(offset);
  }
  // In each quarter of the spread: a few of the 64.
  for (int quarter = 0; quarter < 4; ++quarter) {
    const auto in = std::count_if(offsets.begin(), offsets.end(), [&](double o) {
      return static_cast<int>(4 * o / kLiveTuneSpreadSeconds) == quarter;
    });
    EXPECT_GE(in, 6) << "quarter " << quarter;
  }
}

// Streams whose trackers start before they see their bodies (zeros at weight 0) take their
// offsets from their first observed frames, so they do not all choose together; and the first
// choice comes 2 s (and the offset) after the first observed frame, with that much data.
TEST(LiveStrengthTest, OffsetsComeFromTheFirstObservedFrame) {
  std::vector<size_t> first_effect;
  for (unsigned seed : {3u, 4u}) {
    Curve c = SyntheticCurve(600, 0.01);
    AddNoise(c, seed, 0.003, 0.01);
    c.weight.assign(c.frames(), 1);
    for (size_t k = 0; k < 50; ++k) {
      c.weight[k] = 0;
      std::fill_n(&c.position[3 * k], 3, 0.0);
      std::fill_n(&c.orientation[4 * k], 4, 0.0);
    }
    LiveStrength live({true, true}, SmoothingOptions());
    const auto effective = Feed(live, c, 0, c.frames());
    ASSERT_FALSE(effective.empty());
    const double start = kLiveTuneFirstSeconds + ChoiceOffset(FrameOf(c, 50));
    size_t k = 50;
    while (c.time[k] - c.time[50] < start - 1e-9) ++k;
    EXPECT_EQ(effective[0].first, k + 25) << "seed " << seed;
    first_effect.push_back(effective[0].first);
  }
  EXPECT_NE(first_effect[0], first_effect[1]);
  // Nothing observed for 3.5 s: the first choice judges the 2-3 s observed since.
  Curve late = SyntheticCurve(700, 0.01);
  AddNoise(late, 5, 0.003, 0.01);
  late.weight.assign(late.frames(), 1);
  for (size_t k = 0; k < 350; ++k) late.weight[k] = 0;
  LiveStrength live({true, true}, SmoothingOptions());
  const auto effective = Feed(live, late, 0, late.frames());
  ASSERT_EQ(effective.size(), 1u);
  const double start = kLiveTuneFirstSeconds + ChoiceOffset(FrameOf(late, 350));
  size_t k = 350;
  while (late.time[k] - late.time[350] < start - 1e-9) ++k;
  EXPECT_EQ(effective[0].first, k + 25);
}

// A frame taken as missing (weight 0, its values garbage) counts as a gap in the choice, as a
// weight-0 frame does in a batch request.
TEST(LiveStrengthTest, MissingFramesAreGapsInTheChoice) {
  Curve c = SyntheticCurve(300, 0.01);  // 3 s at 100 Hz
  AddNoise(c, 11, 0.003, 0.01);
  c.weight.assign(c.frames(), 1);
  Curve marked = c;
  for (size_t k : {40, 41, 42, 120}) {
    marked.weight[k] = 0;
    marked.position[3 * k] = std::numeric_limits<double>::quiet_NaN();
    marked.orientation[4 * k + 1] = 1e300;
  }
  LiveStrength live({true, true}, SmoothingOptions());
  const auto effective = Feed(live, marked, 0, marked.frames());
  ASSERT_EQ(effective.size(), 1u);
  // Started at the first frame 2 s (and the offset) in, in effect 0.25 s later.
  const size_t start = FirstChoiceFrame(marked);
  EXPECT_EQ(effective[0].first, start + 25);
  SmoothingOptions batch;
  batch.automatic = true;
  batch.robust_loss = RobustLoss::kNone;
  Curve judged = c;
  for (size_t k : {40, 41, 42, 120}) judged.weight[k] = 0;
  TrackSummary summary;
  Smooth(Frames(judged, 0, start + 1), batch, &summary);
  ASSERT_TRUE(effective[0].second.alpha && effective[0].second.beta);
  EXPECT_DOUBLE_EQ(*effective[0].second.alpha, summary.position.smoothing_weight);
  EXPECT_DOUBLE_EQ(*effective[0].second.beta, summary.orientation.smoothing_weight);
  EXPECT_NEAR(effective[0].second.median_step, 0.01, 1e-12);
}

// Fewer than 10 observed frames in the history: no choice, and the next is tried 5 s later.
TEST(LiveStrengthTest, TooFewFramesGiveNoChoiceUntilTheNextTry) {
  Curve c = SyntheticCurve(900, 0.01);
  c.weight.assign(c.frames(), 1);
  for (size_t k = 0; k < 500; ++k) {
    if (k % 50 != 0) c.weight[k] = 0;  // 5 observed frames in the first 5 s
  }
  LiveStrength live({true, true}, SmoothingOptions());
  const auto effective = Feed(live, c, 0, c.frames());
  ASSERT_EQ(effective.size(), 1u);  // the try 2 s in judged nothing; the one 5 s later did
  EXPECT_EQ(effective[0].first, FirstChoiceFrame(c) + 500 + 25);
}

// A cancelled stream is told so when its choice comes due; one that ends (Abandon) gets no
// choice from the frames it had; destroying either with a choice under way waits for it.
TEST(LiveStrengthTest, CancellationAndTheEndStopAChoiceUnderWay) {
  Curve c = SyntheticCurve(400, 0.01);
  AddNoise(c, 12, 0.003, 0.01);
  const size_t started = FirstChoiceFrame(c) + 10;  // under way, not in effect
  bool cancel = false;
  SmoothingOptions o;
  o.cancelled = [&cancel] { return cancel; };
  {
    LiveStrength live({true, true}, o);
    EXPECT_TRUE(Feed(live, c, 0, started).empty());
    cancel = true;
    absl::Status status;
    EXPECT_TRUE(Feed(live, c, started, c.frames(), &status).empty());
    EXPECT_EQ(status.code(), absl::StatusCode::kCancelled);
  }
  cancel = false;
  {
    LiveStrength live({true, true}, o);
    EXPECT_TRUE(Feed(live, c, 0, started).empty());
    live.Abandon();
    EXPECT_TRUE(Feed(live, c, started, c.frames()).empty());
  }
  {
    LiveStrength live({true, true}, o);
    EXPECT_TRUE(Feed(live, c, 0, started).empty());
  }  // destroyed with its choice under way
}

}  // namespace
}  // namespace posefair::testing
