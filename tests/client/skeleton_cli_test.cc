// `posefair smooth` on skeletons as a user runs it: the CMU take with seeded noise comes out
// closer in world space, zero weights give the file back, per-joint overrides, exclusions and
// pins do what they say, the Blender GLB round-trips, keypoint CSVs take their confidence as
// weights, and bad input fails naming the line or frame without leaving a file.
#include <cmath>
#include <cstdio>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/bvh_file.h"
#include "client/bvh_skeleton.h"
#include "client/file_io.h"
#include "client/gltf_file.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/cli_runner.h"
#include "tests/support/server_process.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

BvhFile Take() {
  absl::StatusOr<BvhFile> f = ReadBvhFile(BundledDataPath("cmu_131_01_walk_2s.bvh"));
  EXPECT_TRUE(f.ok()) << f.status();
  return *std::move(f);
}

// The take with 1 degree of noise on every rotation channel and 0.05 units on the root.
std::string NoisyTake(const BvhFile& f, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  std::vector<double> values = f.values;
  std::vector<uint8_t> replace(f.channels, 0);
  for (const BvhJoint& j : f.joints) {
    for (int d = 0; d < 3; ++d) {
      if (j.has_rotation()) replace[j.rotation_channel[d]] = 1;
      if (j.has_position()) replace[j.position_channel[d]] = 2;
    }
  }
  for (int64_t k = 0; k < f.frames; ++k) {
    for (int c = 0; c < f.channels; ++c) {
      if (replace[c]) values[k * f.channels + c] += (replace[c] == 1 ? 1.0 : 0.05) * noise(rng);
    }
  }
  return FormatBvh(f, values, replace, {});
}

// RMS over frames and joints of the world-position difference.
double WorldRmse(const BvhFile& a, const BvhFile& b) {
  const SkeletonAnimation sa = BvhAnimation(a), sb = BvhAnimation(b);
  double sum = 0;
  size_t count = 0;
  for (int64_t k = 0; k < a.frames; ++k) {
    const double t = k * a.frame_time;
    const std::vector<double> pa = WorldPositions(sa.rig, sa.tracks, t);
    const std::vector<double> pb = WorldPositions(sb.rig, sb.tracks, t);
    for (size_t i = 0; i < pa.size(); ++i) sum += (pa[i] - pb[i]) * (pa[i] - pb[i]);
    count += pa.size() / 3;
  }
  return std::sqrt(sum / count);
}

BvhFile Read(const std::string& path) {
  absl::StatusOr<BvhFile> f = ReadBvhFile(path);
  EXPECT_TRUE(f.ok()) << path << ": " << f.status();
  return f.ok() ? *std::move(f) : BvhFile();
}

TEST(SkeletonCliTest, ANoisyTakeComesOutCloserInWorldSpace) {
  const BvhFile clean = Take();
  const std::string in = Write("noisy.bvh", NoisyTake(clean, 1));
  const std::string out = Scratch("smoothed.bvh");
  const CliRun r = Posefair(absl::StrCat("smooth ", in, " -o ", out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("31 joints smoothed in one request"));
  EXPECT_THAT(r.err, HasSubstr("largest: "));
  const BvhFile noisy = Read(in), smoothed = Read(out);
  ASSERT_EQ(smoothed.frames, clean.frames);
  const double before = WorldRmse(noisy, clean), after = WorldRmse(smoothed, clean);
  std::printf("world RMSE %.4f -> %.4f file units\n", before, after);
  EXPECT_LT(after, 0.7 * before);
  EXPECT_EQ(smoothed.text.substr(0, smoothed.motion_begin), noisy.text.substr(0, noisy.motion_begin));
}

TEST(SkeletonCliTest, ZeroWeightsGiveTheFileBack) {
  const BvhFile in = Take();
  const std::string out = Scratch("same.bvh");
  const CliRun r = Posefair(absl::StrCat("smooth ", BundledDataPath("cmu_131_01_walk_2s.bvh"),
                                         " --alpha 0 --beta 0 -o ", out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const BvhFile back = Read(out);
  ASSERT_EQ(back.values.size(), in.values.size());
  double worst = 0;
  for (size_t i = 0; i < in.values.size(); ++i) {
    worst = std::max(worst, std::abs(std::remainder(back.values[i] - in.values[i], 360.0)));
  }
  EXPECT_LT(worst, 1e-9);
  for (int d = 0; d < 3; ++d) {  // the root's positions exactly
    for (int64_t k = 0; k < in.frames; ++k) {
      const size_t i = k * in.channels + in.joints[0].position_channel[d];
      ASSERT_EQ(back.values[i], in.values[i]);
    }
  }
}

// A BVH saved with a UTF-8 byte-order mark and no .bvh name is still found by its content
// (the sniff had looked for HIERARCHY at byte 0 and read it as a trajectory) and comes back
// with the mark.
TEST(SkeletonCliTest, ATakeWithAByteOrderMarkIsFoundByItsContent) {
  const std::string take = ReadText(BundledDataPath("cmu_131_01_walk_2s.bvh"));
  const std::string in = Write("take-with-mark", absl::StrCat(kUtf8ByteOrderMark, take));
  const std::string out = Scratch("take-with-mark.out");
  const CliRun r = Posefair(absl::StrCat("smooth ", in, " --alpha 0 --beta 0 -o ", out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string back = ReadText(out);
  EXPECT_EQ(back.substr(0, 3), kUtf8ByteOrderMark);
  const absl::StatusOr<BvhFile> f = ParseBvh(back);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->frames, Take().frames);
}

TEST(SkeletonCliTest, OverridesExclusionsAndPinsDoWhatTheySay) {
  const BvhFile clean = Take();
  const std::string in = Write("pins.bvh", NoisyTake(clean, 2));
  const std::string out = Scratch("pins-out.bvh"), report = Scratch("pins.json");
  const CliRun r = Posefair(absl::StrCat(
      "smooth ", in, " -o ", out, " --report ", report,
      " --position-cutoff 4 --orientation-cutoff 4 --joint 'Left*:orientation-cutoff=10'",
      " --exclude-joints 'Right*,RThumb' --pin 0,100-110"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, Not(::testing::ContainsRegex("RightKnee +orientation")));
  const std::vector<std::string> a = Lines(in), b = Lines(out);
  ASSERT_EQ(a.size(), b.size());
  const BvhFile noisy = Read(in);
  const int first = noisy.first_frame_line - 1;
  for (int k = 0; k < noisy.frames; ++k) {
    const bool pinned = k == 0 || (k >= 100 && k <= 110);
    EXPECT_EQ(a[first + k] == b[first + k], pinned) << "frame " << k;
    // An excluded joint's channels keep their text on every line.
    const std::vector<std::string> ta = absl::StrSplit(a[first + k], ' ', absl::SkipEmpty());
    const std::vector<std::string> tb = absl::StrSplit(b[first + k], ' ', absl::SkipEmpty());
    for (const BvhJoint& j : noisy.joints) {
      if (j.name.rfind("Right", 0) != 0 || !j.has_rotation()) continue;
      for (int d = 0; d < 3; ++d) ASSERT_EQ(ta[j.rotation_channel[d]], tb[j.rotation_channel[d]]);
    }
  }
  std::ifstream json(report);
  std::stringstream ss;
  ss << json.rdbuf();
  const std::string text = ss.str();
  EXPECT_THAT(text, HasSubstr("\"largest\""));
  EXPECT_THAT(text, HasSubstr("\"rms_world_displacement\""));
  EXPECT_THAT(text, Not(HasSubstr("\"name\": \"RightKnee\",\n   \"position\"")));
  const CliRun summary = Posefair(absl::StrCat(
      "smooth ", in, " -o ", out, " --position-cutoff 4 --orientation-cutoff 4",
      " --joint 'Left*:orientation-cutoff=10' --joints 'LeftKnee,Hips'"));
  ASSERT_EQ(summary.exit_code, 0) << summary.err;
  EXPECT_THAT(summary.err, HasSubstr("2 joints smoothed"));
  EXPECT_THAT(summary.err, ::testing::ContainsRegex("LeftKnee +orientation +10.00 Hz"));
  EXPECT_THAT(summary.err, ::testing::ContainsRegex("Hips +position +4.00 Hz.*orientation +4.00 Hz"));
}

// The in-process path hands the tracks to the service directly; --server sends them over
// gRPC: the same per-joint options, pins and bytes out.
TEST(SkeletonCliTest, InProcessAndRemoteGiveTheSameFile) {
  ServerProcess server(POSEFAIR_SERVER);
  ASSERT_GT(server.port(), 0);
  const std::string in = Write("remote.bvh", NoisyTake(Take(), 3));
  const std::string local = Scratch("local-out.bvh"), remote = Scratch("remote-out.bvh");
  const std::string options =
      " --joint 'Left*:orientation-cutoff=9' --pin 3,50-60 --exclude-joints 'RThumb'";
  CliRun r = Posefair(absl::StrCat("smooth ", in, " -o ", local, options));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = Posefair(absl::StrCat("smooth ", in, " -o ", remote, options, " --server 127.0.0.1:",
                            server.port()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(local), Lines(remote));
}

TEST(SkeletonCliTest, BadInputFailsNamingTheLineOrFrameAndLeavesNoFile) {
  std::string text = Take().text;
  const size_t last_line = text.rfind('\n', text.size() - 2);
  text.erase(text.rfind(' '));  // the last frame loses its last value
  text += "\n";
  const std::string in = Write("short.bvh", text), out = Scratch("never.bvh");
  CliRun r = Posefair(absl::StrCat("smooth ", in, " -o ", out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("frame 239: 95 values, the header's channels need 96"));
  EXPECT_FALSE(std::ifstream(out).good());
  (void)last_line;
  r = Posefair(absl::StrCat("smooth ", BundledDataPath("cmu_131_01_walk_2s.bvh"), " -o ", out,
                            " --pin 5,240"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("INVALID_ARGUMENT"));
  EXPECT_THAT(r.err, HasSubstr("pinned_frames[1]: frame 240 is out of range"));
  EXPECT_FALSE(std::ifstream(out).good());
  r = Posefair(absl::StrCat("smooth ", BundledDataPath("cmu_131_01_walk_2s.bvh"),
                            " --joint 'Left*:cutoff=3'"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("'cutoff=3' is not one of"));
}

TEST(SkeletonCliTest, PlotsTheChosenJointsInWorldSpace) {
  const std::string in = BundledDataPath("cmu_131_01_walk_2s.bvh");
  const std::string plot = Scratch("feet.png"), out = Scratch("plotted.bvh");
  std::remove(plot.c_str());
  const std::string second = plot.substr(0, plot.size() - 4) + "-Head.png";
  std::remove(second.c_str());
  CliRun r = Posefair(absl::StrCat("smooth ", in, " -o ", out, " --plot ", plot,
                                   " --plot-joints 'LeftToe End,Head'"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::ifstream(plot).good());
  EXPECT_TRUE(std::ifstream(second).good());
  r = Posefair(absl::StrCat("smooth ", in, " -o ", out, " --plot ", plot, " --plot-joints Tail"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--plot-joints: no joint \"Tail\""));
}

TEST(SkeletonCliTest, BlendersGlbRoundTrips) {
  const std::string in = SharedDataPath("cmu_131_01_walk_blender.glb");
  if (in.empty()) GTEST_SKIP() << "../shared/data is not here";
  const std::string out = Scratch("walk.glb");
  EXPECT_EQ(Posefair(absl::StrCat("smooth ", in)).exit_code, 2);  // glTF needs -o
  const CliRun r = Posefair(absl::StrCat("smooth ", in, " -o ", out, " --pin 0"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  absl::StatusOr<GltfFile> a = GltfFile::Read(in), b = GltfFile::Read(out);
  ASSERT_TRUE(a.ok() && b.ok()) << b.status();
  ASSERT_EQ(a->animation().tracks.size(), b->animation().tracks.size());
  ASSERT_EQ(a->animation().rig.joints.size(), b->animation().rig.joints.size());
  double moved = 0;
  for (size_t i = 0; i < a->animation().tracks.size(); ++i) {
    const JointTrack &x = a->animation().tracks[i], &y = b->animation().tracks[i];
    ASSERT_EQ(x.time, y.time);
    for (size_t k = 0; k < x.orientation.size(); ++k) {
      moved = std::max(moved, std::abs(x.orientation[k] - y.orientation[k]));
    }
    for (int c = 0; c < 4 && !x.orientation.empty(); ++c) {
      EXPECT_EQ(x.orientation[c], y.orientation[c]) << x.name << ": key 0 is pinned";
    }
  }
  EXPECT_GT(moved, 1e-4);
}

TEST(SkeletonCliTest, KeypointCsvTakesItsConfidenceAsWeights) {
  std::string csv = "time,x,y,z,confidence,label\n";
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.003);
  for (int k = 0; k < 300; ++k) {
    const double t = k / 30.0;
    const bool lost = k >= 140 && k < 150;
    absl::StrAppend(&csv, t, ",", lost ? 0.0 : std::sin(t) + noise(rng), ",",
                    lost ? 0.0 : std::cos(t) + noise(rng), ",", lost ? 0.0 : 0.5 + noise(rng),
                    ",", lost ? 0.0 : 0.9, ",kp\n");
  }
  const std::string in = Write("keypoints.csv", csv), out = Scratch("keypoints-out.csv");
  const CliRun r = Posefair(absl::StrCat("smooth ", in, " -o ", out, " --position-cutoff 2"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = Lines(out);
  ASSERT_EQ(lines.size(), 301u);
  // A frame of confidence 0 is filled from its neighbours, not pulled to (0, 0, 0).
  const std::vector<std::string> f = absl::StrSplit(lines[1 + 145], ',');
  double x = 0;
  ASSERT_TRUE(absl::SimpleAtod(f[1], &x));
  EXPECT_NEAR(x, std::sin(145 / 30.0), 0.02);
  EXPECT_EQ(f[4], "0");
  EXPECT_EQ(f[5], "kp");
  const std::string bad = Write("bad-confidence.csv", "time,x,y,z,weight\n0,1,2,3,-1\n");
  const CliRun e = Posefair(absl::StrCat("smooth ", bad));
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_THAT(e.err, HasSubstr("line 2: column weight: '-1' is not a number >= 0"));
}

}  // namespace
}  // namespace posefair::testing
