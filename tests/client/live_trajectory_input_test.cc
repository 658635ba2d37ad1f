// LiveTrajectoryInput against the whole-file reader: through a pipe, in pieces of any size,
// every line comes back once, its frame as ParseTrajectory reads it from the whole file, and
// the lines written back are FormatTrajectory's; errors name the input's line.
#include "client/live_trajectory_input.h"

#include <unistd.h>

#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace posefair {
namespace {

using ::testing::HasSubstr;

// Feeds `text` into a pipe `piece` bytes at a time from another thread and reads it back
// line by line; the lines (or the error) in order.
struct Read {
  std::vector<LiveTrajectoryInput::Line> lines;
  absl::Status error;
};
Read ThroughPipe(const std::string& text, size_t piece, bool refuse_invalid = true,
                 PoseRule rule = nullptr) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  std::thread writer([&] {
    for (size_t at = 0; at < text.size(); at += piece) {
      const size_t n = std::min(piece, text.size() - at);
      EXPECT_EQ(write(fds[1], text.data() + at, n), static_cast<ssize_t>(n));
    }
    close(fds[1]);
  });
  LiveTrajectoryInput in(fds[0], std::nullopt, refuse_invalid, std::move(rule));
  Read r;
  while (true) {
    absl::StatusOr<std::optional<LiveTrajectoryInput::Line>> line = in.Next();
    if (!line.ok()) {
      r.error = line.status();
      break;
    }
    if (!*line) break;
    r.lines.push_back(**line);
  }
  writer.join();
  close(fds[0]);
  return r;
}

// Each piece size reads the lines of the whole file: texts tile it, frames are its frames, and
// the frames written back with new values (a shift) make FormatTrajectory's file.
void ExpectAsWholeFile(const std::string& text) {
  const absl::StatusOr<TrajectoryFile> whole = ParseTrajectory(text);
  ASSERT_TRUE(whole.ok()) << whole.status();
  std::vector<double> p = whole->position, q = whole->orientation;
  for (double& v : p) v += 0.125;
  for (size_t i = 0; i < q.size(); i += 4) q[i] = -q[i];
  const std::string expected = FormatTrajectory(*whole, p, q);
  for (size_t piece : {size_t{1}, size_t{7}, size_t{4096}}) {
    SCOPED_TRACE(absl::StrCat("pieces of ", piece, " bytes"));
    const Read r = ThroughPipe(text, piece);
    ASSERT_TRUE(r.error.ok()) << r.error;
    std::string joined, written;
    size_t k = 0;
    for (const LiveTrajectoryInput::Line& line : r.lines) {
      joined += line.text;
      if (!line.frame) {
        written += line.text;
        continue;
      }
      ASSERT_LT(k, whole->time.size());
      const TrajectoryFile& f = *line.frame;
      EXPECT_EQ(f.time[1], whole->time[k]) << "line " << line.number;
      for (int d = 0; d < 3 && !p.empty(); ++d) {
        EXPECT_EQ(f.position[3 + d], whole->position[3 * k + d]);
      }
      for (int d = 0; d < 4 && !q.empty(); ++d) {
        EXPECT_EQ(f.orientation[4 + d], whole->orientation[4 * k + d]);
      }
      written += LiveTrajectoryInput::Format(line, p.empty() ? nullptr : &p[3 * k],
                                             q.empty() ? nullptr : &q[4 * k]);
      ++k;
    }
    EXPECT_EQ(joined, text);
    EXPECT_EQ(k, whole->time.size());
    EXPECT_EQ(written, expected);
    EXPECT_EQ(r.lines.back().number, static_cast<int64_t>(r.lines.size()));
  }
}

TEST(LiveTrajectoryInputTest, TumWithCommentsAnywhere) {
  ExpectAsWholeFile(
      "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
      "1305031102.1758 1.3405 0.6266 1.6575 0.6574 0.6126 -0.2949 -0.3248\n"
      "1305031102.1858 1.3417 0.6248 1.6577 0.6579 0.6123 -0.2943 -0.3244\n"
      "# a comment between frames\n\n"
      "1305031102.1958 1.3422 0.6233 1.6577 0.6583 0.6122 -0.2935 -0.3239\n");
}

// A long preamble (a tracker's settings dump as comments): read as in the whole file, and kept
// with the frames only as far as their reading needs it (not at all).
TEST(LiveTrajectoryInputTest, ALongPreambleIsNotKeptWithEachFrame) {
  std::string text;
  for (int i = 0; i < 2000; ++i) absl::StrAppend(&text, "# setting ", i, " = on\n");
  absl::StrAppend(&text, "0.00 1 2 3 0 0 0 1\n0.01 1.5 2 3 0 0 0 1\n# done\n0.02 2 2 3 0 0 0 1\n");
  ExpectAsWholeFile(text);
  const Read r = ThroughPipe(text, 4096);
  ASSERT_TRUE(r.error.ok()) << r.error;
  EXPECT_LT(r.lines.back().frame->text.view().size(), 64u);
}

TEST(LiveTrajectoryInputTest, EurocNanosecondsAfterTheFirstFrame) {
  ExpectAsWholeFile(
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1]\n"
      "1403636579758555392,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152,1\n"
      "1403636579763555584,4.688177,-1.786770,0.787350,0.534640,-0.152990,-0.826976,-0.082863,2\n"
      "1403636579768555520,4.688028,-1.786598,0.791382,0.535178,-0.152945,-0.826562,-0.083605,3\n");
}

TEST(LiveTrajectoryInputTest, CsvWithAMarkCrLfAUnitAndNoLastNewline) {
  ExpectAsWholeFile(
      "\xEF\xBB\xBF\"time (ms)\",x,y,z,qw,qx,qy,qz,weight\r\n"
      "1000.0,1,2,3,1,0,0,0,1\r\n1010.5,1.1,2,3,1,0,0,0,0.5\r\n"
      "1020.0,1.2,2,3,0.99,0.1,0,0,1");
}

TEST(LiveTrajectoryInputTest, ErrorsNameTheInputsLine) {
  const std::string head = "# c\n1 1 2 3 0 0 0 1\n# d\n2 1 2 3 0 0 0 1\n";
  Read r = ThroughPipe(head + "3 1 x 3 0 0 0 1\n4 1 2 3 0 0 0 1\n", 5);
  EXPECT_EQ(r.lines.size(), 4u);
  EXPECT_THAT(std::string(r.error.message()), HasSubstr("line 5: column ty"));
  r = ThroughPipe(head + "3 1 nan 3 0 0 0 1\n", 64);
  EXPECT_THAT(std::string(r.error.message()), HasSubstr("line 5"));
  r = ThroughPipe(head + "3 1 nan 3 0 0 0 1\n", 64, /*refuse_invalid=*/false);
  ASSERT_TRUE(r.error.ok()) << r.error;
  EXPECT_TRUE(std::isnan(r.lines.back().frame->position[4]));
  const PoseRule unit = [](size_t frame, const double*, const double* q) {
    return q[0] == 1 ? absl::OkStatus() : absl::InvalidArgumentError(absl::StrCat("frame ", frame));
  };
  r = ThroughPipe(head + "3 1 2 3 0 0 0 0\n", 64, true, unit);
  EXPECT_THAT(std::string(r.error.message()), HasSubstr("line 5: frame 2"));  // from 0
  r = ThroughPipe("1 0 0 1 0 1 0 0 0 0 1 0\n", 64);
  EXPECT_THAT(std::string(r.error.message()), HasSubstr("line 1: KITTI poses carry no times"));
}

}  // namespace
}  // namespace posefair
