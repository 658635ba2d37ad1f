// BVH reading and writing: the shared CMU take and files of other layouts (orders, tabs,
// names, position channels off the root), the identity round trip through the skeleton
// tracks, continuity across wraps, the header kept byte for byte, and errors by line.
#include "client/bvh_file.h"

#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "client/bvh_skeleton.h"
#include "client/file_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair {
namespace {

using ::testing::HasSubstr;

// Two roots' worth of layouts: XYZ and YXZ orders, position channels on a child, tabs, a name
// with spaces and non-ASCII letters, "JOINT name {" on one line, CRLF on some lines, and a
// root turning through +-180 degrees.
std::string OddLayout(int frames) {
  std::string s =
      "HIERARCHY\r\n"
      "ROOT root\n{\n\tOFFSET 1 2 3\n"
      "\tCHANNELS 6 Zposition Xposition Yposition Xrotation Yrotation Zrotation\n"
      "  JOINT Left Arm (Äo) {\n    OFFSET 0.5 0 0\n"
      "    CHANNELS 6 Yrotation Xrotation Zrotation Xposition Yposition Zposition\n"
      "    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n}\n"
      "ROOT second\r\n{\r\n OFFSET 0 0 0\r\n CHANNELS 3 Yrotation Zrotation Xrotation\r\n"
      "}\r\nMOTION\nFrames:\t" + std::to_string(frames) + "\nFrame Time: 0.01\n";
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-30, 30);
  for (int k = 0; k < frames; ++k) {
    const double turn = 170 + k * 0.5;  // through 180: written as the file does, wrapped
    const double wrapped = turn > 180 ? turn - 360 : turn;
    absl::StrAppend(&s, 0.1 * k, " ", u(rng), "\t", -u(rng), "  ", u(rng), " ", u(rng), " ",
                    wrapped, " ", u(rng), " ", 95.5, " ", u(rng), " ", u(rng) / 100, " ",
                    u(rng) / 100, " ", u(rng) / 100, " ", u(rng), " ", u(rng), " ", u(rng),
                    k % 3 ? "\n" : "\r\n");
  }
  return s;
}

// The file as the skeleton tracks see it, written back unsmoothed: every angle within 1e-9
// degrees of the input (mod 360) and every position exact.
void ExpectIdentityRoundTrip(const BvhFile& file) {
  const SkeletonAnimation a = BvhAnimation(file);
  std::vector<uint8_t> replace;
  const std::vector<double> values = BvhValues(file, a.tracks, {}, replace);
  const std::string text = FormatBvh(file, values, replace, {});
  absl::StatusOr<BvhFile> back = ParseBvh(text);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->values.size(), file.values.size());
  EXPECT_EQ(text.substr(0, file.motion_begin), file.text.substr(0, file.motion_begin));
  EXPECT_EQ(back->frames, file.frames);
  EXPECT_EQ(back->frame_time, file.frame_time);
  double worst = 0;
  for (const BvhJoint& j : file.joints) {
    for (int d = 0; d < 3; ++d) {
      for (int64_t k = 0; k < file.frames; ++k) {
        if (j.has_position()) {
          const int c = j.position_channel[d];
          ASSERT_EQ(back->values[k * file.channels + c], file.values[k * file.channels + c]);
        }
        if (j.has_rotation()) {
          const int c = j.rotation_channel[d];
          const double diff = back->values[k * file.channels + c] - file.values[k * file.channels + c];
          worst = std::max(worst, std::abs(std::remainder(diff, 360.0)));
        }
      }
    }
  }
  std::printf("largest angle change (mod 360): %.3g degrees\n", worst);
  EXPECT_LT(worst, 1e-9);
}

TEST(BvhFileTest, ReadsTheCmuTakeAsItsHeaderSays) {
  std::string path = testing::SharedDataPath("cmu_131_01_walk.bvh");
  const int64_t frames = path.empty() ? 240 : 994;
  if (path.empty()) path = testing::BundledDataPath("cmu_131_01_walk_2s.bvh");
  absl::StatusOr<BvhFile> f = ReadBvhFile(path);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->frames, frames);
  EXPECT_NEAR(f->frame_time, 0.0083333, 1e-12);
  EXPECT_EQ(f->channels, 6 + 30 * 3);
  int rotating = 0;
  for (const BvhJoint& j : f->joints) rotating += j.has_rotation();
  EXPECT_EQ(rotating, 31);
  EXPECT_EQ(f->joints[0].name, "Hips");
  EXPECT_EQ(f->joints[0].rotation_order, (EulerOrder{2, 1, 0}));
  EXPECT_TRUE(f->joints[0].has_position());
  EXPECT_EQ(f->values[0], 5.23);
  EXPECT_EQ(BvhAnimation(*f).tracks.size(), 31u);
  ExpectIdentityRoundTrip(*f);
}

TEST(BvhFileTest, OtherOrdersLayoutsAndNamesRoundTrip) {
  absl::StatusOr<BvhFile> f = ParseBvh(OddLayout(50));
  ASSERT_TRUE(f.ok()) << f.status();
  ASSERT_EQ(f->joints.size(), 4u);
  EXPECT_EQ(f->joints[1].name, "Left Arm (Äo)");
  EXPECT_EQ(f->joints[1].parent, 0);
  EXPECT_EQ(f->joints[2].name, "Left Arm (Äo) End");
  EXPECT_TRUE(f->joints[2].end_site);
  EXPECT_EQ(f->joints[3].parent, -1);
  EXPECT_EQ(f->joints[0].rotation_order, (EulerOrder{0, 1, 2}));
  EXPECT_EQ(f->joints[1].rotation_order, (EulerOrder{1, 0, 2}));
  EXPECT_EQ(f->joints[3].rotation_order, (EulerOrder{1, 2, 0}));
  EXPECT_EQ(f->joints[0].position_channel, (std::array<int, 3>{1, 2, 0}));
  EXPECT_TRUE(f->joints[1].has_position());
  ExpectIdentityRoundTrip(*f);
}

TEST(BvhFileTest, WrittenAnglesAreContinuousWhereTheInputWraps) {
  absl::StatusOr<BvhFile> f = ParseBvh(OddLayout(50));
  ASSERT_TRUE(f.ok()) << f.status();
  const SkeletonAnimation a = BvhAnimation(*f);
  std::vector<uint8_t> replace;
  const std::vector<double> values = BvhValues(*f, a.tracks, {}, replace);
  const int c = f->joints[0].rotation_channel[2];  // the root's Z: 170 ... 194.5 degrees
  EXPECT_LT(f->values[49 * f->channels + c], 0);  // the input wrapped to -165.5
  for (int k = 1; k < 50; ++k) {
    EXPECT_LT(std::abs(values[k * f->channels + c] - values[(k - 1) * f->channels + c]), 1)
        << "frame " << k;
  }
  EXPECT_NEAR(values[49 * f->channels + c], 194.5, 1e-9);
}

// A UTF-8 byte-order mark before HIERARCHY (a Windows editor's save) is skipped: the file
// reads as without it (it had been "line 1: a BVH file starts with HIERARCHY") and its header,
// the mark among it, writes back byte for byte.
TEST(BvhFileTest, AByteOrderMarkBeforeTheHierarchyIsSkipped) {
  const std::string text = OddLayout(20);
  absl::StatusOr<BvhFile> plain = ParseBvh(text);
  absl::StatusOr<BvhFile> marked = ParseBvh(absl::StrCat(kUtf8ByteOrderMark, text));
  ASSERT_TRUE(marked.ok()) << marked.status();
  EXPECT_EQ(marked->values, plain->values);
  EXPECT_EQ(marked->joints.size(), plain->joints.size());
  ExpectIdentityRoundTrip(*marked);
  EXPECT_EQ(marked->text.substr(0, 3), kUtf8ByteOrderMark);
}

TEST(BvhFileTest, KeptLinesAndUnreplacedChannelsKeepTheirText) {
  const std::string text = OddLayout(10);
  absl::StatusOr<BvhFile> f = ParseBvh(text);
  ASSERT_TRUE(f.ok()) << f.status();
  std::vector<double> values(f->values.size(), 1.0 / 3);
  std::vector<uint8_t> replace(f->channels, 0), keep(10, 0);
  replace[3] = 1;
  keep[4] = 1;
  absl::StatusOr<BvhFile> back = ParseBvh(FormatBvh(*f, values, replace, keep));
  ASSERT_TRUE(back.ok()) << back.status();
  for (int64_t k = 0; k < 10; ++k) {
    const auto [b, e] = f->frame_lines[k];
    const auto [bb, be] = back->frame_lines[k];
    const std::string in = text.substr(b, e - b), out = back->text.substr(bb, be - bb);
    if (k == 4) {
      EXPECT_EQ(out, in);
    } else {
      EXPECT_EQ(back->values[k * f->channels + 3], 0.3333333333);
      EXPECT_EQ(back->values[k * f->channels + 4], f->values[k * f->channels + 4]);
    }
  }
}

TEST(BvhFileTest, NewValuesArePrintedTo1e10WithoutTrailingZeros) {
  const std::string text =
      "HIERARCHY\nROOT r\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\n"
      "MOTION\nFrames: 3\nFrame Time: 0.1\n1 2 3\n4 5 6\n7 8 9\n";
  absl::StatusOr<BvhFile> f = ParseBvh(text);
  ASSERT_TRUE(f.ok()) << f.status();
  const std::vector<double> values = {-1e-12, 1.25,  -3.0000000001, 123456789.5, 1e20, 5e-11,
                                      -0.0,   -2e9, 0.12345678912};
  const std::vector<uint8_t> replace(3, 1);
  const std::string out = FormatBvh(*f, values, replace, {});
  EXPECT_THAT(out, HasSubstr("\n0 1.25 -3.0000000001\n123456789.5 1e+20 0.0000000001\n"
                             "0 -2000000000 0.1234567891\n"));
}

TEST(BvhFileTest, MalformedFilesNameTheLineAndJoint) {
  const std::string good = OddLayout(3);
  auto error = [](const std::string& text) {
    absl::StatusOr<BvhFile> f = ParseBvh(text);
    EXPECT_FALSE(f.ok());
    EXPECT_EQ(f.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(f.status().message());
  };
  EXPECT_THAT(error(good.substr(0, good.find("MOTION"))), HasSubstr("no MOTION"));
  EXPECT_THAT(error("ROOT a\n"), HasSubstr("line 1: a BVH file starts with HIERARCHY"));
  std::string fewer = good;
  fewer.erase(fewer.rfind(' '));  // the last frame loses its last value
  fewer += "\n";
  EXPECT_THAT(error(fewer), HasSubstr("frame 2: 14 values, the header's channels need 15 "
                                      "(joint \"second\" channel Xrotation has none)"));
  std::string word = good;
  word.replace(word.find("95.5"), 4, "abc");
  EXPECT_THAT(error(word), HasSubstr("line 23: frame 0, joint \"Left Arm (Äo)\" channel "
                                     "Xrotation: 'abc' is not a number"));
  std::string nan = good;
  nan.replace(nan.find("95.5"), 4, "nan");
  EXPECT_THAT(error(nan), HasSubstr("'nan' is not finite"));
  std::string count = good;
  count.replace(count.find("Frames:\t3"), 9, "Frames: 4");
  EXPECT_THAT(error(count), HasSubstr("'Frames: 4' but the file has 3 frame lines"));
  std::string channel = good;
  channel.replace(channel.find("Yrotation Zrotation Xrotation"), 9, "Wrotation");
  EXPECT_THAT(error(channel), HasSubstr("joint \"second\": unknown channel 'Wrotation'"));
}

}  // namespace
}  // namespace posefair
