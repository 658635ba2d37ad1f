// The posefair CLI as a user runs it: real tracker files keep every frame and their timestamp
// text, malformed files fail with the line named, bad options with exit code 2.
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <utility>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string FirstField(const std::string& line) { return line.substr(0, line.find(' ')); }

void ExpectSameFramesAndTimestamps(const std::string& input, const std::string& output) {
  const std::vector<std::string> a = Lines(input), b = Lines(output);
  std::vector<std::string> ta, tb;
  for (const std::string& l : a) {
    if (!l.empty() && l[0] != '#') ta.push_back(FirstField(l));
  }
  for (const std::string& l : b) {
    if (!l.empty() && l[0] != '#') tb.push_back(FirstField(l));
  }
  EXPECT_EQ(ta, tb) << input;  // every frame, in order, its timestamp text as written
  EXPECT_GT(ta.size(), 0u);
}

TEST(CliTest, SmoothsTheBundledFileKeepingTimestampsAndComments) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string out = Scratch("smoothed.txt");
  const std::string report = Scratch("report.json");
  const CliRun r = Posefair("smooth " + in + " -o " + out + " --report " + report);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("3000 frames"));
  EXPECT_THAT(r.err, HasSubstr("converged yes"));
  ExpectSameFramesAndTimestamps(in, out);
  EXPECT_EQ(Lines(out)[0], Lines(in)[0]);  // comments kept
  const Curve smoothed = LoadTum(out), original = LoadTum(in);
  EXPECT_GT(PositionRmse(smoothed, original), 0);
  EXPECT_LT(PositionRmse(smoothed, original), 0.001);
  std::ifstream json(report);
  std::stringstream ss;
  ss << json.rdbuf();
  EXPECT_THAT(ss.str(), HasSubstr("\"rmsCorrection\""));  // protobuf's JSON mapping
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The report says why each curve's solve stopped: converged, or capped by --max-iterations.
TEST(CliTest, ReportNamesTheTermination) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string report = Scratch("termination.json");
  CliRun r = Posefair("smooth " + in + " -o " + Scratch("t.txt") + " --report " + report +
                      " --position-cutoff 4 --orientation-cutoff 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(ReadAll(report), HasSubstr("\"termination\": \"TERMINATION_CONVERGENCE\""));
  EXPECT_THAT(r.err, HasSubstr("CONVERGENCE"));
  r = Posefair("smooth " + in + " -o " + Scratch("t.txt") + " --report " + report +
               " --position-cutoff 4 --orientation-cutoff 4 --max-iterations 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(ReadAll(report), HasSubstr("\"termination\": \"TERMINATION_MAX_ITERATIONS\""));
  EXPECT_THAT(ReadAll(report), HasSubstr("1 iterations reached"));
  EXPECT_THAT(r.err, HasSubstr("MAX_ITERATIONS (1 iterations reached"));
}

// A call whose --timeout passes is stopped: no output file, exit 1, and the report says the
// solve was cancelled and why.
TEST(CliTest, ATimedOutSolveReportsCancelled) {
  std::string text;
  for (int i = 0; i < 200000; ++i) {
    const double t = i * 0.001;
    absl::StrAppend(&text, t, " ", std::sin(t), " ", std::cos(t), " ", 0.001 * (i % 7),
                    " 0 0 0 1\n");
  }
  const std::string in = Write("long.txt", text), out = Scratch("never.txt");
  const std::string report = Scratch("cancelled.json");
  std::remove(out.c_str());
  const CliRun r = Posefair("smooth " + in + " -o " + out + " --report " + report +
                            " --timeout 0.001");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("DEADLINE_EXCEEDED"));
  EXPECT_FALSE(std::ifstream(out).good());
  const std::string json = ReadAll(report);
  EXPECT_THAT(json, HasSubstr("\"termination\": \"TERMINATION_CANCELLED\""));
  EXPECT_THAT(json, HasSubstr("\"status\": \"DEADLINE_EXCEEDED\""));
}

// No smoothing flags: the default mode (GCV + Huber), said so in the summary; --plot draws it.
TEST(CliTest, DefaultModeIsAutomaticAndRobustAndPlots) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string plot = Scratch("plot.png"), report = Scratch("auto.json");
  CliRun r = Posefair("smooth " + in + " -o /dev/null --plot " + plot + " --report " + report);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("automatic (GCV), Huber loss"));
  EXPECT_THAT(r.err, HasSubstr("plot written to"));
  std::ifstream png(plot, std::ios::binary);
  char magic[8] = {};
  png.read(magic, 8);
  EXPECT_EQ(std::string(magic, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  std::ifstream json(report);
  std::stringstream ss;
  ss << json.rdbuf();
  EXPECT_THAT(ss.str(), HasSubstr("\"automatic\": true"));
  EXPECT_THAT(ss.str(), HasSubstr("\"robustLoss\": \"ROBUST_LOSS_HUBER\""));
  // Named cutoffs: the paper's least squares; or with a loss asked for.
  r = Posefair("smooth " + in + " -o /dev/null --position-cutoff 6 --orientation-cutoff 6");
  EXPECT_THAT(r.err, HasSubstr("as asked, least squares"));
  r = Posefair("smooth " + in + " -o /dev/null --position-cutoff 6 --robust-loss cauchy --max-gap 0.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("as asked, Cauchy loss"));
  // Bad values are refused before any work.
  EXPECT_EQ(Posefair("smooth " + in + " --robust-loss tukey").exit_code, 2);
  EXPECT_EQ(Posefair("smooth " + in + " --plot out.jpg").exit_code, 2);
  r = Posefair("smooth " + in + " -o /dev/null --automatic --alpha 1e-6");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("option automatic"));
}

TEST(CliTest, EverySharedFileAsItIs) {
  for (const char* name :
       {"freiburg1_xyz-groundtruth.txt", "fr2_desk_groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"}) {
    const std::string in = SharedDataPath(name);
    if (in.empty()) GTEST_SKIP() << "../shared/data is not here";
    const std::string out = Scratch("shared_out.txt");
    const CliRun r = Posefair("smooth " + in + " -o " + out + " --position-cutoff 5");
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.err;
    ExpectSameFramesAndTimestamps(in, out);
  }
}

TEST(CliTest, EurocAndCsvKeepTheirOtherColumns) {
  std::string euroc = "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                      "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1]\n";
  std::string csv = "time,x,y,z,label\n";
  for (int k = 0; k < 200; ++k) {
    const double a = 0.01 * k;
    const std::string stamp = std::to_string(1403636580838555648LL + 5000000LL * k);
    euroc += stamp + "," + std::to_string(std::sin(a)) + ",0.5,0.25," + std::to_string(std::cos(a / 2)) +
             ",0,0," + std::to_string(std::sin(a / 2)) + ",extra" + std::to_string(k) + "\n";
    csv += std::to_string(0.005 * k) + "," + std::to_string(std::cos(a)) + ",1,2,tag" +
           std::to_string(k) + "\n";
  }
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"e.csv", euroc},
                                   {"c.csv", csv}}) {
    const std::string in = Write(name, text);
    const std::string out = Scratch("out_" + name);
    const CliRun r = Posefair("smooth " + in + " -o " + out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::vector<std::string> a = Lines(in), b = Lines(out);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a[0], b[0]);  // header
    for (size_t i = 1; i < a.size(); ++i) {
      EXPECT_EQ(a[i].substr(0, a[i].find(',')), b[i].substr(0, b[i].find(',')));  // timestamp
      EXPECT_EQ(a[i].substr(a[i].rfind(',')), b[i].substr(b[i].rfind(',')));     // extra column
    }
  }
}

// A spreadsheet's export with decimal commas (fields separated by ';') smooths and comes back in
// its own marks, its times as written; the same file with commas and points smooths alike.
TEST(CliTest, DecimalCommaTablesComeBackInTheirOwnMarks) {
  std::string comma = "time [s];x;y;z\r\n", point = "time,x,y,z\r\n";
  for (int k = 0; k < 200; ++k) {
    const std::string line = absl::StrFormat("%.2f;%.4f;2;%.3f\r\n", 0.01 * k,
                                             std::sin(0.05 * k) + 0.001 * (k % 3), 0.002 * k);
    point += absl::StrReplaceAll(line, {{";", ","}});
    comma += absl::StrReplaceAll(line, {{".", ","}});
  }
  const std::string in = Write("comma.csv", comma), out = Scratch("comma_out.csv");
  const std::string plain = Write("point.csv", point), plain_out = Scratch("point_out.csv");
  CliRun r = Posefair("smooth " + in + " -o " + out + " --position-cutoff 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(Posefair("smooth " + plain + " -o " + plain_out + " --position-cutoff 5").exit_code, 0);
  const std::vector<std::string> a = Lines(out), b = Lines(plain_out), c = Lines(in);
  ASSERT_EQ(a.size(), c.size());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a[0], c[0]);
  for (size_t i = 1; i < a.size(); ++i) {
    EXPECT_EQ(a[i].substr(0, a[i].find(';')), c[i].substr(0, c[i].find(';'))) << i;
    EXPECT_EQ(a[i], absl::StrReplaceAll(b[i], {{",", ";"}, {".", ","}})) << i;
  }
}

TEST(CliTest, MalformedFilesNameTheLine) {
  const std::string truncated = Write("truncated.txt", "# c\n1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0\n");
  CliRun r = Posefair("smooth " + truncated + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 3"));
  const std::string text = Write("text.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 zero 0 0 0 0 1\n");
  r = Posefair("smooth " + text + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 2: column ty"));
  const std::string empty = Write("empty.txt", "");
  r = Posefair("smooth " + empty + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("no frames"));
  const std::string unit = Write("unit.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n1.2 0 0 0 0 0 0 0.5\n");
  r = Posefair("smooth " + unit + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 3: frame 2, field orientation: norm 0.5"));
  r = Posefair("smooth /nonexistent/file.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot open /nonexistent/file.txt: No such file or directory"));
  // A failed write says why.
  const std::string good = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  r = Posefair("smooth " + good + " -o /nonexistent/out.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot write /nonexistent/out.txt: No such file or directory"));
}

// A pipe is read to its end ("-" is standard input, "-o -" standard output), with the same
// output as the file; a skeleton through a pipe is not sniffed (that would take its first
// bytes from the read) and asks for --format. A pipe had failed with "Illegal seek".
TEST(CliTest, ReadsPipesAndStandardInput) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string direct = Scratch("pipe_direct.txt"), piped = Scratch("pipe_piped.txt");
  ASSERT_EQ(Posefair("smooth " + in + " -o " + direct).exit_code, 0);
  const std::string cli = POSEFAIR_CLI;
  ASSERT_EQ(std::system(("cat " + in + " | " + cli + " smooth - -o - > " + piped + " 2>/dev/null")
                            .c_str()),
            0);
  EXPECT_EQ(Lines(piped), Lines(direct));
  ASSERT_EQ(std::system(("cat " + in + " | " + cli + " smooth /dev/stdin -o " + piped +
                         " 2>/dev/null")
                            .c_str()),
            0);
  EXPECT_EQ(Lines(piped), Lines(direct));
  const std::string bvh = BundledDataPath("cmu_131_01_walk_2s.bvh");
  const std::string said = Scratch("pipe_said.txt");
  EXPECT_NE(std::system(("cat " + bvh + " | " + cli + " smooth - -o " + piped + " 2>" + said)
                            .c_str()),
            0);
  EXPECT_THAT(ReadText(said), HasSubstr("needs --format bvh"));
  EXPECT_EQ(std::system(("cat " + bvh + " | " + cli + " smooth - --format bvh -o " + piped +
                         " 2>/dev/null")
                            .c_str()),
            0);
}

// -o through a symbolic link replaces the file it names and keeps the link; -o of a device
// (/dev/null, /dev/full) writes into it and leaves it a device (it was renamed over as root).
TEST(CliTest, OutputsThroughLinksAndIntoDevices) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string target = Write("link_target.txt", "old\n");
  const std::string link = Scratch("link.txt");
  std::remove(link.c_str());
  ASSERT_EQ(symlink(target.c_str(), link.c_str()), 0);
  CliRun r = Posefair("smooth " + in + " -o " + link);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  struct stat info {};
  ASSERT_EQ(lstat(link.c_str(), &info), 0);
  EXPECT_TRUE(S_ISLNK(info.st_mode));
  EXPECT_EQ(Lines(target).size(), Lines(in).size());
  r = Posefair("smooth " + in + " -o /dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(stat("/dev/null", &info), 0);
  EXPECT_TRUE(S_ISCHR(info.st_mode));
  r = Posefair("smooth " + in + " -o /dev/full");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot write /dev/full: No space left on device"));
  ASSERT_EQ(stat("/dev/full", &info), 0);
  EXPECT_TRUE(S_ISCHR(info.st_mode));
}

// An output naming the input itself (as written, through a link, a hard link or standard
// input) is refused before any work, with exit code 2, and the input is left as it was.
TEST(CliTest, AnOutputThatIsTheInputIsRefused) {
  const std::string data = ReadText(BundledDataPath("freiburg1_xyz-groundtruth.txt"));
  const std::string in = Write("own_input.txt", data);
  const std::string link = Scratch("own_link.txt"), hard = Scratch("own_hard.txt");
  std::remove(link.c_str());
  std::remove(hard.c_str());
  ASSERT_EQ(symlink(in.c_str(), link.c_str()), 0);
  ASSERT_EQ(::link(in.c_str(), hard.c_str()), 0);
  for (const std::string& command :
       {"smooth " + in + " -o " + in, "smooth " + in + " -o " + link, "smooth - -o " + hard +
        " < " + in, "smooth " + in + " --report " + in, "stream " + in + " -o " + hard}) {
    const CliRun r = Posefair(command);
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr("is the input file")) << command;
    EXPECT_EQ(ReadText(in), data) << command;
  }
  const CliRun ok = Posefair("smooth " + in + " -o " + Scratch("own_output.txt"));
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

TEST(CliTest, StreamsTheBundledFileWithEitherMethod) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string batch = Scratch("batch.txt");
  // The fixed-lag stream names 6 Hz cutoffs (least squares): the batch reference too.
  ASSERT_EQ(Posefair("smooth " + in + " -o " + batch + " --position-cutoff 6 --orientation-cutoff 6")
                .exit_code,
            0);
  for (const char* method : {"fixed-lag", "one-euro"}) {
    const std::string out = Scratch(std::string("stream_") + method + ".txt");
    const std::string cutoffs =
        std::string(method) == "fixed-lag" ? " --position-cutoff 6 --orientation-cutoff 6" : "";
    const CliRun r = Posefair("stream " + in + " -o " + out + " --method " + method + cutoffs);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.err, HasSubstr(std::string("3000 frames streamed (") + method));
    ExpectSameFramesAndTimestamps(in, out);
    EXPECT_EQ(Lines(out)[0], Lines(in)[0]);  // comments kept
    const Curve live = LoadTum(out), original = LoadTum(in), reference = LoadTum(batch);
    EXPECT_LT(PositionRmse(live, original), 0.005) << method;
    if (std::string(method) == "fixed-lag") {
      // Lag 0.1 s at 100 Hz: close to the batch result of the same cutoff.
      EXPECT_LT(PositionRmse(live, reference), 2e-4);
      EXPECT_LT(AngleRms(live, reference), 1e-3);
    }
  }
}

// `stream --automatic` (and a stream naming no weight) chooses the weights from the stream
// (after 2 s): every frame back, and not the 6 Hz result.
TEST(CliTest, StreamsWithAutomaticStrength) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string fixed = Scratch("stream_6hz.txt"), chosen = Scratch("stream_auto.txt");
  const std::string defaults = Scratch("stream_default.txt");
  ASSERT_EQ(
      Posefair("stream " + in + " -o " + fixed + " --position-cutoff 6 --orientation-cutoff 6")
          .exit_code,
      0);
  ASSERT_EQ(Posefair("stream " + in + " -o " + defaults).exit_code, 0);
  const CliRun r = Posefair("stream " + in + " -o " + chosen + " --automatic");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ExpectSameFramesAndTimestamps(in, chosen);
  const Curve a = LoadTum(fixed), b = LoadTum(chosen), original = LoadTum(in);
  EXPECT_GT(PositionRmse(a, b), 1e-6);  // other weights after the first 2 s
  EXPECT_LT(PositionRmse(b, original), 0.005);
  EXPECT_EQ(PositionRmse(b, LoadTum(defaults)), 0);  // no weight named: the same choice
  EXPECT_EQ(Posefair("stream " + in + " -o " + chosen + " --automatic --method one-euro").exit_code,
            1);
}

// Replayed at its own timestamps the file takes its duration and gives the same bytes: the
// result does not depend on when frames arrive, only on their timestamps.
TEST(CliTest, RealtimeReplayTakesTheFileTimeAndGivesTheSameResult) {
  std::string text;
  for (int k = 0; k < 60; ++k) {
    const double t = 0.01 * k;
    text += std::to_string(100 + t) + " " + std::to_string(std::sin(t)) + " 0.5 1 0 0 " +
            std::to_string(std::sin(t / 2)) + " " + std::to_string(std::cos(t / 2)) + "\n";
  }
  const std::string in = Write("short.txt", text);
  const std::string fast = Scratch("fast.txt"), paced = Scratch("paced.txt");
  ASSERT_EQ(Posefair("stream " + in + " -o " + fast + " --lag 0.05").exit_code, 0);
  const auto t0 = std::chrono::steady_clock::now();
  const CliRun r = Posefair("stream " + in + " -o " + paced + " --lag 0.05 --realtime");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GE(seconds, 0.59);
  EXPECT_EQ(Lines(fast), Lines(paced));
}

TEST(CliTest, EverySharedFileStreams) {
  for (const char* name :
       {"freiburg1_xyz-groundtruth.txt", "fr2_desk_groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"}) {
    const std::string in = SharedDataPath(name);
    if (in.empty()) GTEST_SKIP() << "../shared/data is not here";
    for (const char* method : {"fixed-lag", "one-euro"}) {
      const std::string out = Scratch("shared_stream.txt");
      const CliRun r = Posefair("stream " + in + " -o " + out + " --method " + method);
      ASSERT_EQ(r.exit_code, 0) << name << " " << method << ": " << r.err;
      ExpectSameFramesAndTimestamps(in, out);
    }
  }
}

// A stream naming no weight has the robust loss: the summary counts the glitches it rejected
// and names their frames (file frames, from 0).
TEST(CliTest, StreamNamesTheFramesRejectedAsGlitches) {
  Curve c = SyntheticCurve(600, 0.01);
  AddNoise(c, 31, 0.002, 0.005);
  c.position[3 * 250] += 0.05;
  c.position[3 * 420 + 1] -= 0.05;
  std::string text;
  for (size_t k = 0; k < c.frames(); ++k) {
    const double* p = &c.position[3 * k];
    const double* q = &c.orientation[4 * k];
    text += absl::StrFormat("%.4f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", c.time[k] + 1, p[0], p[1],
                            p[2], q[1], q[2], q[3], q[0]);
  }
  const std::string in = Write("glitches.txt", text);
  CliRun r = Posefair("stream " + in + " -o /dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("2 rejected as glitches: frames 250 420\n"));
  r = Posefair("stream " + in + " -o /dev/null --position-cutoff 4 --orientation-cutoff 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0 rejected as glitches\n"));  // named weights: least squares
  // The loss and the gap split are the stream's too: least squares with no weight named, and
  // Huber with one.
  r = Posefair("stream " + in + " -o /dev/null --robust-loss none");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0 rejected as glitches\n"));
  r = Posefair("stream " + in +
               " -o /dev/null --position-cutoff 4 --orientation-cutoff 4 --robust-loss huber");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("2 rejected as glitches: frames 250 420\n"));
  r = Posefair("stream " + in + " -o /dev/null --max-gap -1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("max_gap_seconds"));
}

// The summary says where a stream was split at tracking losses: a 2 s gap splits the default
// stream (its rule: over 1 s), not one naming cutoffs, unless --max-gap asks.
TEST(CliTest, StreamSummaryCountsTheTrackingLossesSplitAt) {
  Curve c = SyntheticCurve(600, 0.01);
  std::string text;
  for (size_t k = 0; k < c.frames(); ++k) {
    const double* p = &c.position[3 * k];
    const double* q = &c.orientation[4 * k];
    text += absl::StrFormat("%.4f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n",
                            c.time[k] + 1 + (k >= 300 ? 2 : 0), p[0], p[1], p[2], q[1], q[2],
                            q[3], q[0]);
  }
  const std::string in = Write("loss.txt", text);
  CliRun r = Posefair("stream " + in + " -o /dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr(", split at 1 tracking loss, "));
  const std::string cutoffs = " --position-cutoff 4 --orientation-cutoff 4";
  r = Posefair("stream " + in + " -o /dev/null" + cutoffs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, Not(HasSubstr("tracking loss")));
  r = Posefair("stream " + in + " -o /dev/null --max-gap 0.5" + cutoffs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr(", split at 1 tracking loss, "));
}

// --lag 0 is no lag (each frame as it arrives), as --lag 0 --lag-frames 0; it had gone over
// the wire as an unset lag, and the server's default 0.1 s was used.
TEST(CliTest, StreamLagZeroIsNoLag) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  const std::string zero = Scratch("lag_zero.txt"), frames = Scratch("lag_zero_frames.txt");
  const std::string tenth = Scratch("lag_tenth.txt");
  ASSERT_EQ(Posefair("stream " + in + " -o " + zero + " --lag 0").exit_code, 0);
  ASSERT_EQ(Posefair("stream " + in + " -o " + frames + " --lag 0 --lag-frames 0").exit_code, 0);
  ASSERT_EQ(Posefair("stream " + in + " -o " + tenth + " --lag 0.1").exit_code, 0);
  EXPECT_EQ(Lines(zero), Lines(frames));
  EXPECT_NE(Lines(zero), Lines(tenth));
}

// A CSV's weight column goes with each streamed frame: a frame of weight 0 is missing, so what
// it holds (here 5 m off, and not a unit quaternion) changes nothing that comes back.
TEST(CliTest, StreamSendsEachFramesWeight) {
  auto csv = [](double x150, const std::string& q150) {
    std::string text = "time,x,y,z,qw,qx,qy,qz,weight\n";
    for (int k = 0; k < 300; ++k) {
      const double t = 0.01 * k;
      text += k == 150 ? absl::StrFormat("%.2f,%.6f,0,0,%s,0\n", t, x150, q150)
                       : absl::StrFormat("%.2f,%.6f,0,0,1,0,0,0,1\n", t, std::sin(t));
    }
    return text;
  };
  const std::string wild = Write("weighted_wild.csv", csv(5, "0.9,0.1,0,0"));
  const std::string tame = Write("weighted_tame.csv", csv(std::sin(1.5), "1,0,0,0"));
  for (const std::string options : {"", " --lag 0.1 --position-cutoff 4 --orientation-cutoff 4"}) {
    const std::string a = Scratch("weighted_wild_out.csv"), b = Scratch("weighted_tame_out.csv");
    const CliRun rw = Posefair("stream " + wild + " -o " + a + options);
    ASSERT_EQ(rw.exit_code, 0) << rw.err;
    const CliRun rt = Posefair("stream " + tame + " -o " + b + options);
    ASSERT_EQ(rt.exit_code, 0) << rt.err;
    const std::vector<std::string> la = Lines(a), lb = Lines(b);
    ASSERT_EQ(la.size(), 301u);
    for (size_t i = 0; i < la.size(); ++i) EXPECT_EQ(la[i], lb[i]) << options << " line " << i + 1;
  }
}

// A tracker's "nan" for a lost marker: `smooth` names its line and column (the service had
// named frame 17 counting from 0), and with --invalid-as-missing fills the frame like any
// missing one: every frame back, no "nan" left, the filled frame between its neighbours.
// `stream` names the line too; a skeleton refuses the option.
TEST(CliTest, SmoothTakesFramesThatAreNotFiniteAsMissing) {
  std::string text = "# lost for a frame\n";
  for (int k = 0; k < 40; ++k) {
    absl::StrAppend(&text, absl::StrFormat("%.3f ", 1.0 + 0.01 * k),
                    k == 17 ? "nan nan nan nan nan nan nan\n"
                            : absl::StrFormat("%.4f 0 0 0 0 0 1\n", 0.01 * k));
  }
  const std::string in = Write("lost.txt", text);
  CliRun r = Posefair("smooth " + in + " -o " + Scratch("lost_out.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 19: column tx: 'nan' is not finite")) << r.err;
  EXPECT_FALSE(std::ifstream(Scratch("lost_out.txt")).good());
  r = Posefair("stream " + in + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 19: column tx")) << r.err;
  const std::string out = Scratch("filled.txt");
  r = Posefair("smooth " + in + " -o " + out + " --invalid-as-missing --position-cutoff 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("1 invalid frames (a value not finite"));
  EXPECT_THAT(ReadText(out), Not(HasSubstr("nan")));
  const Curve filled = LoadTum(out);
  ASSERT_EQ(filled.frames(), 40u);
  EXPECT_GT(filled.position[3 * 17], filled.position[3 * 16]);
  EXPECT_LT(filled.position[3 * 17], filled.position[3 * 18]);
  r = Posefair("smooth " + BundledDataPath("cmu_131_01_walk_2s.bvh") +
               " -o /dev/null --invalid-as-missing");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--invalid-as-missing is for trajectory files"));
}

// A tracker's 0 0 0 0 quaternion for a lost body, and one far from unit norm: the service's
// refusal named by the file's line (smooth, stream, stream live), or with
// --invalid-as-missing both frames filled.
TEST(CliTest, SmoothTakesQuaternionsTheServiceRefusesAsMissing) {
  std::string text = "# lost for two frames\n";
  for (int k = 0; k < 40; ++k) {
    absl::StrAppend(&text, absl::StrFormat("%.3f %.4f 0 0 ", 1.0 + 0.01 * k, 0.01 * k),
                    k == 9 ? "0 0 0 0\n" : k == 12 ? "0.5 0.5 0.5 0.6\n" : "0 0 0 1\n");
  }
  const std::string in = Write("zeros.txt", text), out = Scratch("zeros_out.txt");
  CliRun r = Posefair("smooth " + in + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 11: frame 9, field orientation: zero quaternion "
                               "(--invalid-as-missing takes such frames as missing)"))
      << r.err;
  EXPECT_FALSE(std::ifstream(out).good());
  r = Posefair("stream " + in + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 11: frame 9, field orientation: zero quaternion")) << r.err;
  const std::string said = Scratch("zeros_said.txt");
  EXPECT_NE(std::system(("cat " + in + " | " + POSEFAIR_CLI + " stream - -o " + out + " 2>" +
                         said).c_str()),
            0);
  EXPECT_THAT(ReadText(said), HasSubstr("line 11: frame 9, field orientation: zero quaternion"));
  EXPECT_FALSE(std::ifstream(out).good());
  r = Posefair("smooth " + in + " -o " + out + " --invalid-as-missing --orientation-cutoff 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("2 invalid frames"));
  const Curve filled = LoadTum(out);
  ASSERT_EQ(filled.frames(), 40u);
  for (size_t k : {9u, 12u}) {
    EXPECT_NEAR(filled.q(k).norm(), 1, 1e-12) << k;
    EXPECT_LT(AngleBetween(filled.q(k), Quat::Identity()), 1e-9) << k;  // the rest is identity
  }
}

TEST(CliTest, StreamErrorsAndInvalidFramesAsMissing) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  EXPECT_EQ(Posefair("stream " + in + " --method magic").exit_code, 2);
  EXPECT_EQ(Posefair("stream " + in + " --lag soon").exit_code, 2);
  CliRun r = Posefair("stream " + in + " -o /dev/null --lag -1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("lag_seconds"));
  std::string text;
  for (int k = 0; k < 30; ++k) {
    text += std::to_string(1.0 + 0.01 * k) + (k == 17 ? " 0 0 0 0 0 0 0.5\n" : " 0 0 0 0 0 0 1\n");
  }
  const std::string bad = Write("bad_stream.txt", text);
  r = Posefair("stream " + bad + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 18: frame 17, field orientation"));
  const std::string out = Scratch("missing.txt");
  r = Posefair("stream " + bad + " -o " + out + " --invalid-as-missing");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("1 invalid taken as missing"));
  EXPECT_EQ(LoadTum(out).frames(), 30u);
  const std::string truncated = Write("truncated_stream.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0\n");
  r = Posefair("stream " + truncated + " -o /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("line 2"));
}

TEST(CliTest, BadOptionsExitWithUsage) {
  const std::string in = BundledDataPath("freiburg1_xyz-groundtruth.txt");
  EXPECT_EQ(Posefair("smooth " + in + " --alpha lots").exit_code, 2);
  EXPECT_EQ(Posefair("smooth " + in + " --method magic").exit_code, 2);
  EXPECT_EQ(Posefair("smooth " + in + " --frobnicate 1").exit_code, 2);
  EXPECT_EQ(Posefair("explode").exit_code, 2);
  EXPECT_EQ(Posefair("health").exit_code, 2);
  // Another command's option would be ignored: it is refused, named.
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"smooth " + in + " -o /dev/null --lag 0.05", "--lag"},
           {"smooth " + in + " -o /dev/null --realtime", "--realtime"},
           {"stream " + in + " -o /dev/null --jobs 2", "--jobs"},
           {"stream " + in + " -o /dev/null --position-resolution 1e-4", "--position-resolution"},
           {"health --server localhost:1 -o x", "-o"}}) {
    const CliRun r = Posefair(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_THAT(r.err, HasSubstr(option + " is not an option of `")) << args << ": " << r.err;
  }
  // So is an option for the other kind of input, when there is one input; a folder may mix
  // kinds, each file taking the options that fit it.
  const std::string bvh = BundledDataPath("cmu_131_01_walk_2s.bvh");
  for (const auto& [args, said] : std::vector<std::pair<std::string, std::string>>{
           {"smooth " + in + " -o /dev/null --joints Hips", "--joints is for skeletons"},
           {"smooth " + in + " -o /dev/null --joint 'Hips:position-cutoff=3'", "--joint is for"},
           {"smooth " + in + " -o /dev/null --plot-joints Hips", "--plot-joints is for"},
           {"smooth " + bvh + " -o /dev/null --rate 100", "--rate is for KITTI poses"},
           {"smooth " + bvh + " -o /dev/null --times " + in, "--times is for KITTI poses"}}) {
    const CliRun r = Posefair(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_THAT(r.err, HasSubstr(said)) << args << ": " << r.err;
  }
  const std::string folder = Scratch("mixed_kinds");
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  std::filesystem::copy_file(in, folder + "/take.txt");
  std::filesystem::copy_file(bvh, folder + "/walk.bvh");
  const CliRun mixed = Posefair("smooth " + folder + " -o " + Scratch("mixed_kinds_out") +
                                " --joints Hips");
  EXPECT_EQ(mixed.exit_code, 0) << mixed.err;
}

// Writes `n` TUM lines of the test motion at steps `step` (one per line, %.*f with `decimals`),
// with seeded noise of `noise_m` per position axis.
std::string TumFile(const std::string& name, int n, const std::vector<double>& times,
                    int decimals, double noise_m, double start = 0) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, noise_m);
  std::string text;
  for (int k = 0; k < n; ++k) {
    const double t = times[k] - start;
    const double half = 0.15 * std::sin(0.05 * t);
    absl::StrAppend(&text, absl::StrFormat("%.6f %.*f %.*f %.*f %.*f %.*f %.*f %.*f\n",
                                           times[k], decimals, 3 * std::sin(0.02 * t) + noise(rng),
                                           decimals, 2 * std::cos(0.013 * t) + noise(rng),
                                           decimals, 0.5 * std::sin(0.04 * t) + noise(rng),
                                           decimals, 0.0, decimals, 0.0, decimals,
                                           std::sin(half), decimals, std::cos(half)));
  }
  return Write(name, text);
}

// Low-rate tracks and irregular keyframes: smoothed whole, the choice named as automatic.
TEST(CliTest, LowRateAndIrregularTracksAreSmoothedWhole) {
  std::vector<double> gps, keys{0};
  for (int k = 0; k < 600; ++k) gps.push_back(1.7e9 + 1.4 * k);  // 0.7 Hz
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> step(0.5, 3);
  for (int k = 1; k < 32; ++k) keys.push_back(keys.back() + step(rng));
  for (const auto& [name, times, start] :
       {std::tuple{"gps.txt", gps, 1.7e9}, std::tuple{"keys.txt", keys, 0.0}}) {
    const std::string in = TumFile(name, static_cast<int>(times.size()), times, 4, 0.05, start);
    const std::string out = Scratch(std::string("smoothed_") + name);
    const CliRun r = Posefair("smooth " + in + " -o " + out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.err, Not(HasSubstr("split at tracking losses"))) << r.err;
    EXPECT_THAT(r.err, Not(HasSubstr("as asked"))) << r.err;
    EXPECT_THAT(r.err, HasSubstr("position:    cutoff")) << r.err;
    EXPECT_THAT(r.err, HasSubstr("automatic (GCV)")) << r.err;
    EXPECT_THAT(r.err, Not(HasSubstr("correction rms 0.000 mm"))) << r.err;
    ExpectSameFramesAndTimestamps(in, out);
  }
}

// The summary says where each weight came from: named, default for too few instants, or an
// automatic choice at the end of the search (and which end).
TEST(CliTest, TheSummaryNamesHowEachWeightWasChosen) {
  // A clean capture of a motion whose acceleration wanders at every frame (a drone's): only
  // interpolation explains it, so GCV runs to the top of its range.
  std::mt19937 rng(5);
  std::normal_distribution<double> jerk(0, 0.3);
  std::string text;
  double a = 0, v = 0, p = 0;
  std::vector<double> times;
  for (int k = 0; k < 2000; ++k) {
    times.push_back(k * 0.005);
    absl::StrAppend(&text, absl::StrFormat("%.3f %.6f %.6f 1.0 0 0 0 1\n", k * 0.005, p, -p));
    a += jerk(rng);
    v += a * 0.005;
    p += v * 0.005;
  }
  const std::string clean = Write("clean.txt", text);
  const std::string report = Scratch("bound.json");
  CliRun r = Posefair("smooth " + clean + " -o " + Scratch("c.txt") + " --report " + report);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("at the search's highest cutoff (90.00 Hz)")) << r.err;
  EXPECT_THAT(ReadAll(report), HasSubstr("\"searchBound\": \"SEARCH_BOUND_HIGHEST_CUTOFF\""))
      << ReadAll(report);
  EXPECT_THAT(ReadAll(report), HasSubstr("\"weightChoice\": \"WEIGHT_CHOICE_AUTOMATIC\""));
  r = Posefair("smooth " + TumFile("five.txt", 5, times, 4, 0.01) + " -o " + Scratch("f.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("default (too few instants"));
  r = Posefair("smooth " + clean + " -o " + Scratch("n.txt") + " --position-cutoff 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("cutoff 5.00 Hz as asked"));
}

// The summary gives the rate the times say; times in nanoseconds (a TUM file written with a
// ROS stamp) are smoothed as asked but warned of, naming the step (they had given "0.00 Hz"
// cutoffs and a choice at the end of the search, silently).
TEST(CliTest, TheSummaryGivesTheRateAndWarnsOfTimesInAnotherUnit) {
  std::vector<double> seconds, nanoseconds;
  for (int k = 0; k < 400; ++k) {
    seconds.push_back(k * 0.005);
    nanoseconds.push_back(1.7e18 + k * 5e6);
  }
  CliRun r = Posefair("smooth " + TumFile("s.txt", 400, seconds, 4, 0.01) + " -o " +
                      Scratch("s_out.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("400 frames (400 instants, 200 Hz median rate)")) << r.err;
  EXPECT_THAT(r.err, Not(HasSubstr("warning"))) << r.err;
  r = Posefair("smooth " + TumFile("ns.txt", 400, nanoseconds, 4, 0.01, 1.7e18) + " -o " +
               Scratch("ns_out.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: the median step between frames is 5e+06 s")) << r.err;
}

// A clean 200 Hz capture printed with 6 decimals: next to no outliers.
TEST(CliTest, ACleanFilePrintedWithSixDecimalsHasNextToNoOutliers) {
  std::vector<double> times;
  for (int k = 0; k < 16702; ++k) times.push_back(1403715273.262143 + k * 0.005);
  const std::string in = TumFile("clean200.txt", 16702, times, 6, 0, times[0]);
  const std::string report = Scratch("clean.json");
  const CliRun r = Posefair("smooth " + in + " -o " + Scratch("c200.txt") + " --report " + report);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string json = ReadAll(report);
  int64_t outliers = 0;
  for (size_t at = json.find("\"outliers\": \""); at != std::string::npos;
       at = json.find("\"outliers\": \"", at + 1)) {
    outliers += std::stoll(json.substr(at + 13));
  }
  EXPECT_LE(outliers, 0.01 * 16702) << r.err;
}

// KITTI poses with their times: every line back, and no smoothing returns the input.
TEST(CliTest, KittiPosesRoundTrip) {
  std::string poses, times;
  for (int k = 0; k < 200; ++k) {
    const double yaw = 0.01 * k, c = std::cos(yaw), s = std::sin(yaw);
    absl::StrAppend(&poses, absl::StrFormat("%.17g %.17g 0 %.17g %.17g %.17g 0 %.17g 0 0 1 %.17g\n",
                                            c, -s, 0.8 * k, s, c, 0.02 * k, 0.001 * k));
    absl::StrAppend(&times, absl::StrFormat("%e\n", 0.1 * k));
  }
  const std::string in = Write("poses.txt", poses), t = Write("times.txt", times);
  const std::string out = Scratch("kitti_out.txt");
  CliRun r = Posefair("smooth " + in + " --times " + t + " -o " + out + " --alpha 0 --beta 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> a = Lines(in), b = Lines(out);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    std::istringstream x(a[i]), y(b[i]);
    for (int f = 0; f < 12; ++f) {
      double u, v;
      x >> u;
      y >> v;
      EXPECT_NEAR(u, v, 1e-9) << "line " << i + 1 << " field " << f;
    }
  }
  r = Posefair("smooth " + in + " --rate 10 -o " + Scratch("kitti_rate.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(Scratch("kitti_rate.txt")).size(), a.size());
  r = Posefair("stream " + in + " --times " + t + " -o " + Scratch("kitti_stream.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(Scratch("kitti_stream.txt")).size(), a.size());
  r = Posefair("smooth " + in + " -o " + Scratch("kitti_none.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("--times FILE"));
  EXPECT_FALSE(std::ifstream(Scratch("kitti_none.txt")).good());
  EXPECT_EQ(Posefair("smooth " + in + " --rate -3").exit_code, 2);
}

}  // namespace
}  // namespace posefair::testing
