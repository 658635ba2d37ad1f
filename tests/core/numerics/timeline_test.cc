// Timeline: repeated times collapse into instants, and a range of instants is a timeline of its
// own that agrees with one built from that range's frame times.
#include "core/numerics/internal/timeline.h"

#include <vector>

#include "gtest/gtest.h"

namespace posefair {
namespace {

void ExpectSame(const Timeline& a, const Timeline& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.frame_count(), b.frame_count());
  EXPECT_EQ(a.uniform(), b.uniform());
  EXPECT_EQ(a.UniformStep(), b.UniformStep());
  EXPECT_EQ(a.MedianStep(), b.MedianStep());
  for (int64_t j = 0; j < a.size(); ++j) {
    EXPECT_EQ(a.instants()[j], b.instants()[j]) << j;
    EXPECT_EQ(a.FrameBegin(j + 1), b.FrameBegin(j + 1)) << j;
  }
}

TEST(TimelineTest, RepeatedTimesAreOneInstant) {
  const std::vector<double> time = {0, 0.01, 0.01, 0.01, 0.02, 0.03, 0.03};
  const Timeline tl(time);
  EXPECT_TRUE(tl.has_repeated_times());
  EXPECT_EQ(tl.size(), 4);
  EXPECT_EQ(tl.frame_count(), 7);
  EXPECT_EQ(tl.FrameBegin(1), 1);
  EXPECT_EQ(tl.FrameBegin(2), 4);
  EXPECT_EQ(tl.FrameBegin(4), 7);
}

TEST(TimelineTest, ARangeOfInstantsIsTheTimelineOfItsFrames) {
  // Repeated times inside and outside the range, a long step outside it.
  const std::vector<double> time = {0, 0.01, 0.01, 0.02, 0.03, 0.03, 0.03, 0.04, 0.05, 0.5};
  const Timeline whole(time);
  for (int64_t first = 0; first < whole.size(); ++first) {
    for (int64_t end = first + 1; end <= whole.size(); ++end) {
      const Timeline part(whole, first, end);
      const std::vector<double> frames(time.begin() + whole.FrameBegin(first),
                                       time.begin() + whole.FrameBegin(end));
      SCOPED_TRACE(testing::Message() << "instants [" << first << ", " << end << ")");
      ExpectSame(part, Timeline(frames));
    }
  }
  // Steps uniform in a range but not in the whole.
  EXPECT_FALSE(whole.uniform());
  EXPECT_TRUE(Timeline(whole, 2, 5).uniform());
}

}  // namespace
}  // namespace posefair
