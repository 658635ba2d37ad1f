// SplitAtGaps: pieces end at observed instants around gaps longer than the limit, shorter gaps
// stay inside a piece, and every instant is in exactly one piece or held at the nearer end.
#include "core/batch/internal/gaps.h"

#include <set>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace posefair {
namespace {

using Pieces = std::vector<std::pair<int64_t, int64_t>>;

// Every instant exactly once, in a piece or held.
void ExpectPartition(const TrackPieces& p, int64_t m) {
  std::multiset<int64_t> seen;
  for (const auto& [b, e] : p.pieces) {
    for (int64_t j = b; j < e; ++j) seen.insert(j);
  }
  for (const auto& [j, source] : p.held) seen.insert(j);
  ASSERT_EQ(static_cast<int64_t>(seen.size()), m);
  for (int64_t j = 0; j < m; ++j) EXPECT_EQ(seen.count(j), 1u) << j;
}

TEST(GapsTest, ShortGapsStayInOnePiece) {
  const std::vector<double> t = {0, 1, 2, 3, 4, 5};
  const Timeline tl(t);
  const std::vector<double> w = {1, 0, 1, 0, 0, 1};  // gaps of 2 and 3 s
  const TrackPieces p = SplitAtGaps(tl, w, 3.0);
  EXPECT_EQ(p.pieces, Pieces({{0, 6}}));
  EXPECT_TRUE(p.held.empty());
  // Steps of 1 s against a limit of 0.5 s: every instant is a piece of its own.
  EXPECT_EQ(SplitAtGaps(tl, {}, 0.5).pieces, Pieces({{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 6}}));
}

TEST(GapsTest, LongInteriorGapSplitsAndItsFramesGoToTheNearerEnd) {
  // Observed at 0..3 s and 10..13 s; frames at 4..9 s are missing.
  std::vector<double> t, w;
  for (int k = 0; k <= 13; ++k) {
    t.push_back(k);
    w.push_back(k <= 3 || k >= 10 ? 1.0 : 0.0);
  }
  const Timeline tl(t);
  const TrackPieces p = SplitAtGaps(tl, w, 2.0);
  EXPECT_EQ(p.pieces, Pieces({{0, 4}, {10, 14}}));
  const std::vector<std::pair<int64_t, int64_t>> held = {{4, 3}, {5, 3}, {6, 3},
                                                         {7, 10}, {8, 10}, {9, 10}};
  EXPECT_EQ(p.held, held);
  ExpectPartition(p, tl.size());
}

TEST(GapsTest, TimeJumpsWithoutFramesSplitToo) {
  const std::vector<double> t = {0, 0.01, 0.02, 5.0, 5.01, 5.02};
  const Timeline tl(t);
  const TrackPieces p = SplitAtGaps(tl, {}, 1.0);
  EXPECT_EQ(p.pieces, Pieces({{0, 3}, {3, 6}}));
  EXPECT_TRUE(p.held.empty());
}

TEST(GapsTest, LongLeadingAndTrailingLossesAreHeld) {
  std::vector<double> t, w;
  for (int k = 0; k < 20; ++k) {
    t.push_back(k);
    w.push_back(k >= 5 && k < 15 ? 1.0 : 0.0);
  }
  const Timeline tl(t);
  TrackPieces p = SplitAtGaps(tl, w, 2.0);
  EXPECT_EQ(p.pieces, Pieces({{5, 15}}));
  for (const auto& [j, source] : p.held) EXPECT_EQ(source, j < 5 ? 5 : 14) << j;
  ExpectPartition(p, tl.size());
  // Within the limit they stay in the piece (to be extrapolated by the energy).
  p = SplitAtGaps(tl, w, 10.0);
  EXPECT_EQ(p.pieces, Pieces({{0, 20}}));
}

TEST(GapsTest, IsolatedObservationIsItsOwnPiece) {
  std::vector<double> t, w;
  for (int k = 0; k < 30; ++k) {
    t.push_back(k);
    w.push_back(k < 5 || k == 15 || k >= 25 ? 1.0 : 0.0);
  }
  const Timeline tl(t);
  const TrackPieces p = SplitAtGaps(tl, w, 3.0);
  EXPECT_EQ(p.pieces, Pieces({{0, 5}, {15, 16}, {25, 30}}));
  ExpectPartition(p, tl.size());
  // One observation in all: it holds the whole track.
  std::vector<double> one(30, 0.0);
  one[7] = 1;
  const TrackPieces q = SplitAtGaps(tl, one, 100.0);
  EXPECT_EQ(q.pieces, Pieces({{7, 8}}));
  for (const auto& [j, source] : q.held) EXPECT_EQ(source, 7);
  ExpectPartition(q, tl.size());
}

TEST(GapsTest, RepeatedTimesAreInstants) {
  const std::vector<double> t = {0, 0, 1, 1, 9, 9, 10};
  const Timeline tl(t);  // instants 0, 1, 9, 10
  const std::vector<double> w = {0, 1, 1, 0, 0, 1, 1};
  const TrackPieces p = SplitAtGaps(tl, w, 2.0);
  EXPECT_EQ(p.pieces, Pieces({{0, 2}, {2, 4}}));
}

}  // namespace
}  // namespace posefair
