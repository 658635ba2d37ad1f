// The per-track options rule (EffectiveOptions, Track.options in posefair.proto) and pinned
// frame indices to flags.
#include "server/track_codec.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace posefair {
namespace {

using ::testing::HasSubstr;

TEST(EffectiveOptionsTest, NoTrackOptionsKeepsTheRequests) {
  v1::SmoothingOptions request;
  request.set_alpha(2);
  request.set_tolerance(1e-8);
  v1::Track track;
  EXPECT_EQ(EffectiveOptions(request, track).SerializeAsString(), request.SerializeAsString());
}

TEST(EffectiveOptionsTest, ANamedCutoffReplacesThatCurvesWeightOnly) {
  v1::SmoothingOptions request;
  request.set_alpha(2);
  request.set_beta(3);
  request.set_tolerance(1e-8);
  v1::Track track;
  track.mutable_options()->set_position_cutoff_hz(8);
  const v1::SmoothingOptions o = EffectiveOptions(request, track);
  EXPECT_FALSE(o.has_alpha());
  EXPECT_EQ(o.position_cutoff_hz(), 8);
  EXPECT_EQ(o.beta(), 3);
  EXPECT_FALSE(o.has_orientation_cutoff_hz());
  EXPECT_EQ(o.tolerance(), 1e-8);
}

TEST(EffectiveOptionsTest, AutomaticAndNamedWeightsReplaceEachOther) {
  v1::SmoothingOptions request;
  request.set_automatic(true);
  v1::Track track;
  track.mutable_options()->set_beta(1e-4);
  v1::SmoothingOptions o = EffectiveOptions(request, track);
  EXPECT_FALSE(o.automatic());  // a named curve and automatic cannot go together
  EXPECT_EQ(o.beta(), 1e-4);

  request.Clear();
  request.set_position_cutoff_hz(4);
  request.set_orientation_cutoff_hz(5);
  track.mutable_options()->Clear();
  track.mutable_options()->set_automatic(true);
  o = EffectiveOptions(request, track);
  EXPECT_TRUE(o.automatic());
  EXPECT_FALSE(o.has_position_cutoff_hz());
  EXPECT_FALSE(o.has_orientation_cutoff_hz());
}

TEST(EffectiveOptionsTest, SetFieldsReplaceAndUnsetOnesKeep) {
  v1::SmoothingOptions request;
  request.set_robust_loss(v1::ROBUST_LOSS_CAUCHY);
  request.set_max_iterations(7);
  request.set_max_gap_seconds(2);
  v1::Track track;
  v1::SmoothingOptions* own = track.mutable_options();
  own->set_robust_loss(v1::ROBUST_LOSS_NONE);
  own->set_output_sign(v1::OUTPUT_SIGN_MATCH_INPUT);
  own->set_position_resolution(1e-4);
  const v1::SmoothingOptions o = EffectiveOptions(request, track);
  EXPECT_EQ(o.robust_loss(), v1::ROBUST_LOSS_NONE);
  EXPECT_EQ(o.output_sign(), v1::OUTPUT_SIGN_MATCH_INPUT);
  EXPECT_EQ(o.max_iterations(), 7);
  EXPECT_EQ(o.max_gap_seconds(), 2);
  EXPECT_EQ(o.position_resolution(), 1e-4);
  EXPECT_FALSE(o.has_orientation_resolution());
}

TEST(PinnedFlagsTest, IndicesBecomeFlagsAndBadOnesAreNamed) {
  v1::Track t;
  for (int k = 0; k < 5; ++k) t.add_time(k);
  std::vector<uint8_t> flags;
  ASSERT_TRUE(PinnedFlags(t, flags).ok());
  EXPECT_TRUE(flags.empty());
  t.add_pinned_frames(1);
  t.add_pinned_frames(4);
  ASSERT_TRUE(PinnedFlags(t, flags).ok());
  EXPECT_EQ(flags, (std::vector<uint8_t>{0, 1, 0, 0, 1}));
  t.add_pinned_frames(5);
  absl::Status s = PinnedFlags(t, flags);
  EXPECT_THAT(std::string(s.message()), HasSubstr("pinned_frames[2]: frame 5 is out of range"));
  t.set_pinned_frames(2, 3);
  s = PinnedFlags(t, flags);
  EXPECT_THAT(std::string(s.message()), HasSubstr("pinned_frames[2]: frame 3 does not come after"));
}

}  // namespace
}  // namespace posefair
