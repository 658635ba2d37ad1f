// Live automatic strength on its own: frames taken as missing do not reach the choice, too few
// frames give no choice, and the stream's cancellation and end stop a choice under way.
#include "core/live/internal/live_strength.h"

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
  // Started at the first frame 2 s in, in effect 0.25 s later.
  const size_t start = 200;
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
  Curve c = SyntheticCurve(800, 0.01);
  c.weight.assign(c.frames(), 1);
  for (size_t k = 0; k < 500; ++k) {
    if (k % 50 != 0) c.weight[k] = 0;  // 5 observed frames in the first 5 s
  }
  LiveStrength live({true, true}, SmoothingOptions());
  const auto effective = Feed(live, c, 0, c.frames());
  ASSERT_EQ(effective.size(), 1u);  // the try at 2 s judged nothing; the one at 7 s did
  EXPECT_EQ(effective[0].first, 700u + 25);
}

// A cancelled stream is told so when its choice comes due; one that ends (Abandon) gets no
// choice from the frames it had; destroying either with a choice under way waits for it.
TEST(LiveStrengthTest, CancellationAndTheEndStopAChoiceUnderWay) {
  Curve c = SyntheticCurve(400, 0.01);
  AddNoise(c, 12, 0.003, 0.01);
  bool cancel = false;
  SmoothingOptions o;
  o.cancelled = [&cancel] { return cancel; };
  {
    LiveStrength live({true, true}, o);
    EXPECT_TRUE(Feed(live, c, 0, 210).empty());
    cancel = true;
    absl::Status status;
    EXPECT_TRUE(Feed(live, c, 210, c.frames(), &status).empty());
    EXPECT_EQ(status.code(), absl::StatusCode::kCancelled);
  }
  cancel = false;
  {
    LiveStrength live({true, true}, o);
    EXPECT_TRUE(Feed(live, c, 0, 210).empty());
    live.Abandon();
    EXPECT_TRUE(Feed(live, c, 210, c.frames()).empty());
  }
  {
    LiveStrength live({true, true}, o);
    EXPECT_TRUE(Feed(live, c, 0, 210).empty());
  }  // destroyed with its choice under way
}

}  // namespace
}  // namespace posefair::testing
