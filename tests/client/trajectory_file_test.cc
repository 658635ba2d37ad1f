// The four file formats: detection, columns, nanosecond times, errors with line numbers, and
// writing back with timestamps, comments and other columns untouched.
#include "client/trajectory_file.h"

#include <algorithm>
#include <string>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "client/file_io.h"
#include "client/kitti_pose.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace posefair {
namespace {

using ::testing::HasSubstr;

constexpr char kEuroc[] =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1]\n"
    "1403636580838555648,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152,0.5\n"
    "1403636580843555328,4.688177,-1.786770,0.787350,0.534640,-0.152990,-0.826976,-0.082863,0.25\n"
    "1403636580848555520,4.688028,-1.786598,0.791382,0.535178,-0.152945,-0.826562,-0.083605,1e-3\n";

constexpr char kCsv[] =
    "time,label,qw,qx,qy,qz\n"
    "0.000,a,1,0,0,0\n"
    "0.010,b,0.9999875,0.005,0,0\n"
    "0.020,c,0.99995,0.01,0,0\n";

constexpr char kTum[] =
    "# ground truth\n"
    "1305031098.6659 1.3563 0.6305 1.6380 0.6132 0.5962 -0.3311 -0.3986\n"
    "# a comment between frames\n"
    "1305031098.6758 1.3543 0.6306 1.6360 0.6129 0.5966 -0.3316 -0.3980\n";

TEST(TrajectoryFileTest, DetectsEachFormat) {
  EXPECT_EQ(ParseTrajectory(kEuroc)->format, FileFormat::kEuroc);
  EXPECT_EQ(ParseTrajectory(kCsv)->format, FileFormat::kCsv);
  EXPECT_EQ(ParseTrajectory(kTum)->format, FileFormat::kTum);
}

TEST(TrajectoryFileTest, EurocColumnsAndNanosecondTimes) {
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(kEuroc);
  ASSERT_TRUE(f.ok()) << f.status();
  ASSERT_EQ(f->time.size(), 3u);
  EXPECT_EQ(f->time[0], 0);
  EXPECT_NEAR(f->time[1], 0.004999680, 1e-12);  // integer ns difference, then seconds
  EXPECT_EQ(f->position[0], 4.688319);
  EXPECT_EQ(f->orientation[0], 0.534108);  // scalar first
  EXPECT_EQ(f->orientation[1], -0.153029);
}

TEST(TrajectoryFileTest, TumIsScalarLastOnDiskScalarFirstInMemory) {
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(kTum);
  ASSERT_TRUE(f.ok());
  ASSERT_EQ(f->time.size(), 2u);
  EXPECT_EQ(f->orientation[0], -0.3986);
  EXPECT_EQ(f->orientation[1], 0.6132);
}

TEST(TrajectoryFileTest, CsvWithOrientationOnlyAndAnExtraColumn) {
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(kCsv);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_TRUE(f->position.empty());
  ASSERT_EQ(f->orientation.size(), 12u);
  EXPECT_EQ(f->orientation[4], 0.9999875);
}

TEST(TrajectoryFileTest, WritingBackKeepsEverythingButThePoses) {
  for (const char* text : {kEuroc, kCsv, kTum}) {
    absl::StatusOr<TrajectoryFile> f = ParseTrajectory(text);
    ASSERT_TRUE(f.ok());
    std::vector<double> p = f->position, q = f->orientation;
    for (double& v : p) v += 1;
    for (double& v : q) v = -v;
    const std::string out = FormatTrajectory(*f, p, q);
    absl::StatusOr<TrajectoryFile> back = ParseTrajectory(out, f->format);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->position, p);  // shortest round-trip text: exact
    EXPECT_EQ(back->orientation, q);
    ASSERT_EQ(back->lines.size(), f->lines.size());
    for (size_t i = 0; i < f->lines.size(); ++i) {
      if (!f->lines[i].data) {
        EXPECT_EQ(back->LineText(i), f->LineText(i));
        continue;
      }
      EXPECT_EQ(back->Fields(i)[f->time_column], f->Fields(i)[f->time_column]);
    }
  }
  // Unchanged values write back byte for byte where they were already shortest, and columns
  // that are not poses (the velocity's "1e-3") exactly as they were.
  absl::StatusOr<TrajectoryFile> e = ParseTrajectory(kEuroc);
  const std::string again = FormatTrajectory(*e, e->position, e->orientation);
  EXPECT_THAT(again, HasSubstr("1403636580838555648,4.688319,-1.786938,0.783338,0.534108,"
                               "-0.153029,-0.827383,-0.082152,0.5\n"));
  EXPECT_THAT(again, HasSubstr(",1e-3\n"));
}

// `text` with every line ending in CR LF.
std::string WithCrLf(absl::string_view text) {
  return absl::StrReplaceAll(text, {{"\n", "\r\n"}});
}

// A file from Windows reads as the same frames and writes back with CR LF on every line, the
// frames' lines too (they had come back with LF alone), whether the line's last field is a pose
// value (TUM's qw) or another column (EuRoC's velocity).
TEST(TrajectoryFileTest, CrLfLineEndingsAreReadAndKept) {
  for (const char* text : {kEuroc, kCsv, kTum}) {
    const absl::StatusOr<TrajectoryFile> lf = ParseTrajectory(text);
    const absl::StatusOr<TrajectoryFile> crlf = ParseTrajectory(WithCrLf(text));
    ASSERT_THAT(crlf, IsOk());
    EXPECT_EQ(crlf->format, lf->format);
    EXPECT_EQ(crlf->time, lf->time);
    EXPECT_EQ(crlf->position, lf->position);
    EXPECT_EQ(crlf->orientation, lf->orientation);
    std::vector<double> p = lf->position, q = lf->orientation;
    for (double& v : p) v += 1;
    const std::string out = FormatTrajectory(*crlf, p, q);
    EXPECT_EQ(out, WithCrLf(FormatTrajectory(*lf, p, q))) << text;
  }
}

// A UTF-8 byte-order mark (a spreadsheet's CSV, a Windows editor's TUM file) is no part of the
// first line: the header is found (it had been "no time column" for a CSV and 9 columns for a
// TUM header), a first data line parses, and the file writes back with the mark.
TEST(TrajectoryFileTest, AByteOrderMarkIsSkippedAndKept) {
  constexpr char kTumNoHeader[] =
      "1305031098.6659 1.3563 0.6305 1.6380 0.6132 0.5962 -0.3311 -0.3986\n"
      "1305031098.6758 1.3543 0.6306 1.6360 0.6129 0.5966 -0.3316 -0.3980\n";
  for (const char* text : {kEuroc, kCsv, kTum, kTumNoHeader}) {
    const absl::StatusOr<TrajectoryFile> plain = ParseTrajectory(text);
    const absl::StatusOr<TrajectoryFile> marked =
        ParseTrajectory(absl::StrCat(kUtf8ByteOrderMark, text));
    ASSERT_THAT(marked, IsOk()) << text;
    EXPECT_EQ(marked->format, plain->format);
    EXPECT_EQ(marked->time, plain->time);
    EXPECT_EQ(marked->position, plain->position);
    EXPECT_EQ(marked->orientation, plain->orientation);
    EXPECT_EQ(FormatTrajectory(*marked, marked->position, marked->orientation),
              absl::StrCat(kUtf8ByteOrderMark,
                           FormatTrajectory(*plain, plain->position, plain->orientation)));
  }
  const absl::StatusOr<std::vector<double>> times =
      ParseTimes(absl::StrCat(kUtf8ByteOrderMark, "0.5\r\n0.6\r\n"));
  ASSERT_THAT(times, IsOk());
  EXPECT_EQ(*times, (std::vector<double>{0.5, 0.6}));
}

// R's write.csv and spreadsheets quote the header's names (and R a first column of row names):
// the columns are found (it had been "no time column") and the header and the quoted column
// write back as they were.
TEST(TrajectoryFileTest, QuotedHeaderNames) {
  const std::string quoted =
      "\"\",\"time\",\"label\",\"qw\",\"qx\",\"qy\",\"qz\"\n"
      "\"1\",0.000,a,1,0,0,0\n"
      "\"2\",0.010,b,0.9999875,0.005,0,0\n"
      "\"3\",0.020,c,0.99995,0.01,0,0\n";
  const absl::StatusOr<TrajectoryFile> f = ParseTrajectory(quoted);
  ASSERT_THAT(f, IsOk());
  const absl::StatusOr<TrajectoryFile> plain = ParseTrajectory(kCsv);
  EXPECT_EQ(f->time, plain->time);
  EXPECT_EQ(f->orientation, plain->orientation);
  EXPECT_EQ(FormatTrajectory(*f, f->position, f->orientation), quoted);
}

// A spreadsheet's export where the comma is the decimal mark (fields separated by ';'), and one
// separated by ';' with decimal points: read as the same CSV with commas and points, written
// back byte for byte (text columns with '.', ',' and ';' in quotes too) and with new values in
// the file's own marks. It had been refused (a semicolon table), and before that read as one
// column.
TEST(TrajectoryFileTest, SemicolonTablesWithDecimalCommasOrPoints) {
  const absl::StatusOr<TrajectoryFile> plain =
      ParseTrajectory("time,x,y,z,note\n0.0,1.5,2,3,a\n0.01,1.25,2,3.5,b\n");
  ASSERT_THAT(plain, IsOk());
  for (const std::string text : {"time;x;y;z;note\n0,0;1,5;2;3;\"v1.2, ok\"\n"
                                 "0,01;1,25;2;3,5;x.y\n",
                                 "time;x;y;z;note\r\n0.0;1.5;2;3;\"a,b\"\r\n"
                                 "0.01;1.25;2;3.5;c\r\n"}) {
    SCOPED_TRACE(text);
    const absl::StatusOr<TrajectoryFile> f = ParseTrajectory(text);
    ASSERT_THAT(f, IsOk());
    EXPECT_EQ(f->format, FileFormat::kCsv);
    EXPECT_EQ(f->separator, ';');
    EXPECT_EQ(f->time, plain->time);
    EXPECT_EQ(f->position, plain->position);
    EXPECT_EQ(f->position_resolution, plain->position_resolution);
    EXPECT_EQ(FormatTrajectory(*f, f->position, {}), text);
    std::vector<double> moved = f->position;
    moved[0] = 0.75;
    const std::string out = FormatTrajectory(*f, moved, {});
    EXPECT_THAT(out, HasSubstr(f->decimal_mark == ',' ? "0,0;0,75;2;3;" : "0.0;0.75;2;3;"));
    const absl::StatusOr<TrajectoryFile> again = ParseTrajectory(out);
    ASSERT_THAT(again, IsOk());
    EXPECT_EQ(again->position, moved);
  }
  const absl::StatusOr<TrajectoryFile> comma = ParseTrajectory("time;x;y;z\n0,0;1,5;2;3\n");
  ASSERT_THAT(comma, IsOk());
  EXPECT_EQ(comma->decimal_mark, ',');
  // Comments before the header (an export's note), kept.
  const std::string noted = "# exported\ntime;x;y;z\n0,0;1,5;2;3\n";
  const absl::StatusOr<TrajectoryFile> with_note = ParseTrajectory(noted);
  ASSERT_THAT(with_note, IsOk());
  EXPECT_EQ(with_note->position, comma->position);
  EXPECT_EQ(FormatTrajectory(*with_note, with_note->position, {}), noted);
  const absl::StatusOr<TrajectoryFile> plain_note =
      ParseTrajectory("# exported\n# by hand\ntime,x,y,z\n0.0,1.5,2,3\n");
  ASSERT_THAT(plain_note, IsOk());
  EXPECT_EQ(plain_note->position, comma->position);
  // Errors quote the field as the file has it.
  EXPECT_THAT(ParseTrajectory("time;x;y;z\n0,0;1,5;2;3\n0,1;1,5x;2;3\n").status().message(),
              HasSubstr("line 3: column x: '1,5x' is not a number"));
}

// A CSV's curves by their usual names: TUM's (tx, and qx,qy,qz,qw in its order), pos_x /
// position_x, q_w / quat_w / orientation_w, in any column order, read as the canonical names.
TEST(TrajectoryFileTest, CsvColumnsGoByTheirUsualNames) {
  constexpr char kCanonical[] =
      "time,x,y,z,qw,qx,qy,qz\n0.0,1,2,3,1,0,0,0\n0.01,1.5,2.5,3.5,0.9999875,0.005,0,0\n";
  const absl::StatusOr<TrajectoryFile> canonical = ParseTrajectory(kCanonical);
  ASSERT_THAT(canonical, IsOk());
  for (const char* text : {
           "#timestamp,tx,ty,tz,qx,qy,qz,qw\n0.0,1,2,3,0,0,0,1\n"
           "0.01,1.5,2.5,3.5,0.005,0,0,0.9999875\n",
           "t,pos_x,pos_y,pos_z,quat_w,quat_x,quat_y,quat_z\n0.0,1,2,3,1,0,0,0\n"
           "0.01,1.5,2.5,3.5,0.9999875,0.005,0,0\n",
           "time,q_w,q_x,q_y,q_z,position_x,position_y,position_z\n0.0,1,0,0,0,1,2,3\n"
           "0.01,0.9999875,0.005,0,0,1.5,2.5,3.5\n",
           "time,orientation_w,orientation_x,orientation_y,orientation_z,x [m],y [m],z [m]\n"
           "0.0,1,0,0,0,1,2,3\n0.01,0.9999875,0.005,0,0,1.5,2.5,3.5\n"}) {
    const absl::StatusOr<TrajectoryFile> f = ParseTrajectory(text);
    ASSERT_THAT(f, IsOk()) << text;
    EXPECT_EQ(f->format, FileFormat::kCsv);
    EXPECT_EQ(f->time, canonical->time) << text;
    EXPECT_EQ(f->position, canonical->position) << text;
    EXPECT_EQ(f->orientation, canonical->orientation) << text;
  }
}

// A tracker's "nan" for a lost marker: an error naming the line and column, or with
// as_missing a missing frame (weight 0) and its count. Frames already of weight 0 may hold
// anything; a time that is not finite is an error either way.
TEST(TrajectoryFileTest, FramesThatAreNotFiniteAreNamedOrMissing) {
  const std::string tum = absl::StrReplaceAll(kTum, {{"1.6360 0.6129", "1.6360 nan"}});
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(tum);
  ASSERT_THAT(f, IsOk());
  absl::StatusOr<int64_t> taken = TakeInvalidFrames(*f, false);
  EXPECT_EQ(taken.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(taken.status().message(), HasSubstr("line 4: column qx: 'nan' is not finite"));
  taken = TakeInvalidFrames(*f, true);
  ASSERT_THAT(taken, IsOk());
  EXPECT_EQ(*taken, 1);
  EXPECT_EQ(f->weight, (std::vector<double>{1, 0}));
  // A rule's refusal of a pose of finite values: its message at the frame's line.
  f = ParseTrajectory(kTum);
  ASSERT_THAT(f, IsOk());
  const PoseRule second_refused = [](size_t frame, const double* p, const double* q) {
    EXPECT_TRUE(p != nullptr && q != nullptr);
    return frame == 1 ? absl::InvalidArgumentError("frame 1: refused") : absl::OkStatus();
  };
  EXPECT_THAT(TakeInvalidFrames(*f, false, second_refused).status().message(),
              HasSubstr("line 4: frame 1: refused (--invalid-as-missing takes"));
  taken = TakeInvalidFrames(*f, true, second_refused);
  ASSERT_THAT(taken, IsOk());
  EXPECT_EQ(*taken, 1);
  EXPECT_EQ(f->weight, (std::vector<double>{1, 0}));
  constexpr char kWeighted[] =
      "time,x,y,z,weight\n0.0,1,2,3,1\n0.01,inf,2,3,1\n0.02,nan,nan,nan,0\n";
  f = ParseTrajectory(kWeighted);
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(TakeInvalidFrames(*f, false).status().message(),
              HasSubstr("line 3: column x: 'inf' is not finite"));
  taken = TakeInvalidFrames(*f, true);
  ASSERT_THAT(taken, IsOk());
  EXPECT_EQ(*taken, 1);  // the third frame was missing already
  EXPECT_EQ(f->weight, (std::vector<double>{1, 0, 0}));
  f = ParseTrajectory("time,x,y,z\n0.0,1,2,3\nnan,1,2,3\n");
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(TakeInvalidFrames(*f, true).status().message(),
              HasSubstr("line 3: column time: 'nan' is not finite"));
  // Empty cells (pandas, trackers' exports) and R's NA are no values, read as "nan" is.
  f = ParseTrajectory("time,x,y,z\n0.0,1,2,3\n0.01,1,,3\n0.02,NA,n/a,na\n0.03,1,2,3\n");
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(TakeInvalidFrames(*f, false).status().message(),
              HasSubstr("line 3: column y: '' is no value"));
  taken = TakeInvalidFrames(*f, true);
  ASSERT_THAT(taken, IsOk());
  EXPECT_EQ(*taken, 2);
  EXPECT_EQ(f->weight, (std::vector<double>{1, 0, 0, 1}));
}

// A CSV's time column in the unit its header names: nanoseconds exactly (as EuRoC's), ms and
// us relative to the first frame, so epoch stamps keep their resolution; the stamps write back
// as they were. A unit posefair does not read is refused by name (it had been read as seconds).
TEST(TrajectoryFileTest, TheTimeColumnsUnitIsTheHeaders) {
  for (const auto& [header, first, second] :
       {std::tuple{"timestamp [ns]", "1700000000000000000", "1700000000010000000"},
        std::tuple{"time (ms)", "1700000000000", "1700000000010"},
        std::tuple{"t[us]", "1700000000000000", "1700000000010000"},
        std::tuple{"time [s]", "0.5", "0.51"}}) {
    const std::string text = absl::StrCat(header, ",x,y,z\n", first, ",1,2,3\n", second,
                                          ",1,2,3.5\n");
    const absl::StatusOr<TrajectoryFile> f = ParseTrajectory(text);
    ASSERT_THAT(f, IsOk()) << header;
    ASSERT_EQ(f->time.size(), 2u);
    EXPECT_NEAR(f->time[1] - f->time[0], 0.01, 1e-15) << header;
    EXPECT_EQ(FormatTrajectory(*f, f->position, f->orientation), text) << header;
  }
  const absl::StatusOr<TrajectoryFile> frames =
      ParseTrajectory("time [frames],x,y,z\n0,1,2,3\n1,1,2,3\n");
  EXPECT_THAT(frames.status().message(),
              HasSubstr("line 1: the time column 'time [frames]' is in a unit posefair does not "
                        "read"));
}

TEST(TrajectoryFileTest, ErrorsNameTheLineAndColumn) {
  EXPECT_THAT(std::string(ParseTrajectory("1 2 3\n").status().message()), HasSubstr("line 1"));
  EXPECT_THAT(std::string(ParseTrajectory("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 x 1\n").status().message()),
              HasSubstr("line 2: column qz"));
  EXPECT_THAT(std::string(ParseTrajectory("time,a,b\n0,1,2\n").status().message()),
              HasSubstr("x,y,z"));
  EXPECT_THAT(std::string(ParseTrajectory("x,y,z\n0,1,2\n").status().message()),
              HasSubstr("no time column"));
  EXPECT_THAT(
      std::string(ParseTrajectory(std::string(kEuroc) + "12.5,0,0,0,1,0,0,0,0\n").status().message()),
      HasSubstr("line 5: column timestamp"));
}

// Two KITTI poses: a turn about z and a translation, printed as KITTI does (%e, 6 digits).
constexpr char kKitti[] =
    "1.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 "
    "0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00\n"
    "9.998477e-01 -1.745241e-02 0.000000e+00 1.500000e-01 1.745241e-02 9.998477e-01 "
    "0.000000e+00 -2.000000e-02 0.000000e+00 0.000000e+00 1.000000e+00 8.000000e-01\n";

TEST(TrajectoryFileTest, KittiPosesWithTheirTimes) {
  EXPECT_EQ(ParseTrajectory(kKitti, std::nullopt, FrameTimes{{}, 10})->format, FileFormat::kKitti);
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(kKitti, FileFormat::kKitti, {{0.5, 0.6}, 0});
  ASSERT_THAT(f, IsOk());
  EXPECT_EQ(f->time, (std::vector<double>{0.5, 0.6}));
  EXPECT_EQ(f->position, (std::vector<double>{0, 0, 0, 0.15, -0.02, 0.8}));
  ASSERT_EQ(f->orientation.size(), 8u);
  EXPECT_NEAR(2 * std::atan2(f->orientation[7], f->orientation[4]), 1.0 * M_PI / 180, 1e-6);
  const absl::StatusOr<TrajectoryFile> at_rate = ParseTrajectory(kKitti, std::nullopt, {{}, 10});
  ASSERT_THAT(at_rate, IsOk());
  EXPECT_EQ(at_rate->time, (std::vector<double>{0, 0.1}));
  // %e with 6 digits: a step relative to each value, zeros saying nothing; the finest is
  // ty's -2e-02 and r12's -1.745241e-02.
  EXPECT_DOUBLE_EQ(f->position_resolution, 1e-8);
  EXPECT_DOUBLE_EQ(f->orientation_resolution, 1e-8);
}

TEST(TrajectoryFileTest, KittiWritesOrthonormalMatricesAndKeepsEveryLine) {
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(kKitti, std::nullopt, {{}, 10});
  ASSERT_THAT(f, IsOk());
  const std::string out = FormatTrajectory(*f, f->position, f->orientation);
  absl::StatusOr<TrajectoryFile> back = ParseTrajectory(out, std::nullopt, {{}, 10});
  ASSERT_THAT(back, IsOk());
  ASSERT_EQ(back->lines.size(), f->lines.size());
  for (size_t i = 0; i < f->position.size(); ++i) EXPECT_EQ(back->position[i], f->position[i]);
  for (size_t line = 0; line < back->lines.size(); ++line) {
    const std::vector<absl::string_view> fields = back->Fields(line);
    double r[9];
    for (int c = 0; c < 9; ++c) r[c] = std::stod(std::string(fields[kKittiRotationFields[c]]));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += r[3 * i + k] * r[3 * j + k];
        EXPECT_NEAR(dot, i == j ? 1 : 0, 1e-12) << back->LineText(line);
      }
    }
  }
}

// A lost pose written with NaN in its matrix (no nearest rotation): named by its line and
// entry, or with as_missing a missing frame, written back filled as a rotation matrix.
TEST(TrajectoryFileTest, KittiPosesThatAreNotFiniteAreNamedOrMissing) {
  const std::string lost = absl::StrCat(
      "1 0 0 0 0 1 0 0 0 0 1 0\n", "1 0 0 0.1 0 nan 0 0 0 0 1 0\n", "1 0 0 0.2 0 1 0 0 0 0 1 0\n");
  absl::StatusOr<TrajectoryFile> f = ParseTrajectory(lost, std::nullopt, {{}, 10});
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(TakeInvalidFrames(*f, false).status().message(),
              HasSubstr("line 2: column r22: 'nan' is not finite"));
  ASSERT_THAT(TakeInvalidFrames(*f, true), IsOk());
  EXPECT_EQ(f->weight, (std::vector<double>{1, 0, 1}));
  std::vector<double> q = f->orientation;
  for (int d = 0; d < 4; ++d) q[4 + d] = d == 0 ? 1 : 0;  // the fill: the identity
  EXPECT_THAT(FormatTrajectory(*f, f->position, q), HasSubstr("\n1 0 0 0.1 0 1 0 0 0 0 1 0\n"));
}

TEST(TrajectoryFileTest, KittiErrorsNameTheLine) {
  EXPECT_THAT(ParseTrajectory(kKitti, FileFormat::kKitti),
              StatusIs(absl::StatusCode::kInvalidArgument, "--times FILE"));
  EXPECT_THAT(ParseTrajectory(kKitti, FileFormat::kKitti, {{0.1, 0.2, 0.3}, 0}),
              StatusIs(absl::StatusCode::kInvalidArgument, "3 times for 2 poses"));
  EXPECT_THAT(ParseTrajectory(kTum, std::nullopt, {{}, 10}),
              StatusIs(absl::StatusCode::kInvalidArgument, "for KITTI poses"));
  std::string scaled = kKitti;
  scaled.replace(scaled.find("9.998477e-01"), 12, "1.998477e+00");
  EXPECT_THAT(ParseTrajectory(scaled, std::nullopt, {{}, 10}),
              StatusIs(absl::StatusCode::kInvalidArgument, "line 2: the rotation is not orthonormal"));
  std::string short_line = kKitti;
  short_line.replace(short_line.find(" 8.000000e-01"), 13, "");
  EXPECT_THAT(ParseTrajectory(short_line, FileFormat::kKitti, {{}, 10}),
              StatusIs(absl::StatusCode::kInvalidArgument, "line 2: expected 12 columns, found 11"));
  std::string word = kKitti;
  word.replace(word.find("1.500000e-01"), 12, "x");
  EXPECT_THAT(ParseTrajectory(word, FileFormat::kKitti, {{}, 10}),
              StatusIs(absl::StatusCode::kInvalidArgument, "line 2: column tx: 'x'"));
}

TEST(TrajectoryFileTest, ResolutionIsTheFinestStepEachColumnPrinted) {
  // TUM's 4 decimals: 1e-4 m, and 2e-4 rad for the quaternion's 1e-4.
  absl::StatusOr<TrajectoryFile> tum = ParseTrajectory(kTum);
  ASSERT_THAT(tum, IsOk());
  EXPECT_DOUBLE_EQ(tum->position_resolution, 1e-4);
  EXPECT_DOUBLE_EQ(tum->orientation_resolution, 2e-4);
  // EuRoC's 6 decimals; trailing zeros dropped on one line do not coarsen a column.
  absl::StatusOr<TrajectoryFile> euroc = ParseTrajectory(kEuroc);
  ASSERT_THAT(euroc, IsOk());
  EXPECT_DOUBLE_EQ(euroc->position_resolution, 1e-6);
  // The CSV's "1" does not hide the 1e-7 of "0.9999875"; qy and qz print only zeros.
  absl::StatusOr<TrajectoryFile> csv = ParseTrajectory(kCsv);
  ASSERT_THAT(csv, IsOk());
  EXPECT_EQ(csv->position_resolution, 0);  // no position columns
  EXPECT_DOUBLE_EQ(csv->orientation_resolution, 2 * 1e-7);
  // An identity printed "1 0 0 0" on every line sets no floor of 2 rad: the finest column rules.
  absl::StatusOr<TrajectoryFile> still =
      ParseTrajectory("0.00 0.1234 0.5 1 0 0 0 1\n0.01 0.1235 0.5 1 0 0 0 1\n");
  ASSERT_THAT(still, IsOk());
  EXPECT_DOUBLE_EQ(still->position_resolution, 1e-4);
  EXPECT_EQ(still->orientation_resolution, 0);  // only "1" and "0": unknown
}

// Files of several megabytes are parsed in parts on every core: the same columns, lines and
// errors (by line number) as one pass would give, across the parts' boundaries.
TEST(TrajectoryFileTest, LongFilesParseInPartsAsInOnePass) {
  constexpr int kFrames = 60000;  // ~4 MB: more than one part
  std::string tum = "# a long capture\n";
  std::string euroc = "#timestamp,p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],"
                      "q_RS_y [],q_RS_z []\n";
  for (int i = 0; i < kFrames; ++i) {
    absl::StrAppend(&tum, 100 + i * 0.01, " ", i * 1e-3, " 0.5 -", i * 2e-3, " 0 0 0 1\n");
    absl::StrAppend(&euroc, 1403636580838555648 + int64_t{5000000} * i, ",", i * 1e-3,
                    ",0.25,0,1,0,0,0\n");
    if (i == kFrames / 2) tum += "# halfway\n";
  }
  for (const std::string& text : {tum, euroc}) {
    absl::StatusOr<TrajectoryFile> f = ParseTrajectory(text);
    ASSERT_THAT(f, IsOk());
    ASSERT_EQ(f->time.size(), static_cast<size_t>(kFrames));
    ASSERT_EQ(f->position.size(), 3u * kFrames);
    for (int i = 0; i < kFrames; i += 997) {
      EXPECT_EQ(f->position[3 * i], std::stod(absl::StrCat(i * 1e-3))) << i;
      if (f->format == FileFormat::kEuroc) {
        EXPECT_NEAR(f->time[i], i * 5e-3, 1e-9) << i;
      }
      if (f->format == FileFormat::kTum) {
        EXPECT_EQ(f->time[i], std::stod(absl::StrCat(100 + i * 0.01)));
      }
    }
    size_t data = 0;
    for (size_t i = 0; i < f->lines.size(); ++i) data += f->lines[i].data;
    EXPECT_EQ(data, static_cast<size_t>(kFrames));
    EXPECT_EQ(FormatTrajectory(*f, f->position, f->orientation).size() > 0, true);
    EXPECT_EQ(f->position_resolution, 1e-3);  // the finest step printed in any part: "0.001"
  }
  // A bad value deep in the second part is named by its own line.
  const size_t at = tum.find("\n", tum.size() * 3 / 4) + 1;  // the start of a line
  const size_t line = static_cast<size_t>(std::count(tum.begin(), tum.begin() + at, '\n')) + 1;
  std::string bad = tum;
  bad.replace(at, bad.find(' ', at) - at, "x");
  EXPECT_THAT(std::string(ParseTrajectory(bad).status().message()),
              HasSubstr(absl::StrCat("line ", line, ": column timestamp: 'x'")));
  // The earliest of two errors in different parts wins.
  bad.replace(tum.find("\n", 1000) + 1, 3, "1 2");
  EXPECT_THAT(std::string(ParseTrajectory(bad).status().message()), HasSubstr("columns, found"));
}

}  // namespace
}  // namespace posefair
