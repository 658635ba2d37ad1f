// Tracker files as the CLI reads and writes them: TUM, EuRoC ground-truth CSV, plain CSV
// with a header and KITTI poses, parsed into packed columns and written back with everything else untouched.
#ifndef POSEFAIR_CLIENT_TRAJECTORY_FILE_H_
#define POSEFAIR_CLIENT_TRAJECTORY_FILE_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "client/file_io.h"
#include "client/kitti_pose.h"

namespace posefair {

enum class FileFormat {
  // `timestamp tx ty tz qx qy qz qw`, spaces, seconds, scalar last, `#` comments.
  kTum,
  // EuRoC ground truth: `#timestamp, p_RS_R_x [m], ..., q_RS_w [], q_RS_x [], ...` header,
  // nanosecond integer timestamps, scalar first, further columns (velocities, biases) kept.
  kEuroc,
  // A header line (after any '#' comment lines without a comma) naming the columns: `time`
  // (or `t`, `timestamp`) in seconds, and `x,y,z` and/or `qw,qx,qy,qz`, and optionally
  // `weight` (or `confidence`): the frame's weight in D, >= 0, 0 for a missing frame
  // (markerless keypoints with their confidence); any other columns are kept. Fields are
  // separated by commas, or by semicolons with decimal commas or points (separator).
  kCsv,
  // KITTI odometry poses: `r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz`, spaces, no
  // timestamps (times from FrameTimes); rotations are read as their nearest unit quaternion
  // and written back as orthonormal matrices.
  kKitti,
};

// Parses "tum", "euroc", "csv" or "kitti".
absl::StatusOr<FileFormat> FormatFromName(absl::string_view name);

struct TrajectoryFile {
  FileFormat format = FileFormat::kTum;
  // The file as read, and every line of it as a span of `text` (without its '\n'); data lines
  // are split into fields again when written, so unchanged fields go back as they were
  // (timestamps byte for byte). Class invariant: the lines tile `text` in order, each but the
  // last ending where the next begins, less its '\n' (a line is stored as its start alone:
  // 8 bytes a frame of the peak memory, not 16).
  FileBytes text;
  struct Line {
    uint64_t begin : 63;
    uint64_t data : 1;
  };
  std::vector<Line> lines;
  // Where line i ends (its '\n', or the end of the text).
  size_t LineEnd(size_t i) const {
    if (i + 1 < lines.size()) return lines[i + 1].begin - 1;
    const absl::string_view all = text.view();
    return !all.empty() && all.back() == '\n' ? all.size() - 1 : all.size();
  }
  absl::string_view LineText(size_t i) const {
    return text.view().substr(lines[i].begin, LineEnd(i) - lines[i].begin);
  }
  // The fields of line i as the reader split it (TUM and KITTI: by spaces and tabs, the line
  // trimmed; CSV and EuRoC: by commas).
  std::vector<absl::string_view> Fields(size_t i) const;
  int time_column = -1;
  int position_columns[3] = {-1, -1, -1};         // x, y, z
  int orientation_columns[4] = {-1, -1, -1, -1};  // w, x, y, z
  int weight_column = -1;                         // CSV only
  // A CSV as spreadsheets export it where the comma is the decimal mark: fields separated by
  // ';', numbers with ',' or '.' for their decimal mark. `text` then holds the file with those
  // bytes exchanged for ',' and '.' ('.' for ';' when the mark is ','), one for one, so that it
  // reads as a CSV; the writer exchanges them back, every other byte as it was.
  char separator = ',';
  char decimal_mark = '.';
  // Seconds per unit of the time column: EuRoC's nanoseconds, or the unit a CSV header gives
  // its time column in brackets or parentheses (`timestamp [ns]`, `time (ms)`: s, ms, us, ns).
  // Times in another unit than seconds are read relative to the first frame's (integers of
  // nanoseconds exactly), so epoch stamps keep their resolution.
  double time_unit = 1;

  // Per data frame, in file order. EuRoC times are seconds after the first frame, computed in
  // integer nanoseconds so equal and ordered stamps stay so.
  std::vector<double> time;
  std::vector<double> position;     // x, y, z per frame, or empty
  std::vector<double> orientation;  // w, x, y, z per frame, or empty
  std::vector<double> weight;       // per frame, or empty (all 1)

  // The finest step each curve's values were written with, read off the digits: the smallest
  // step any line printed in any of the curve's columns, values of 0 and integers left out
  // ("0" or an identity's "1" tell nothing). The finest, not the coarsest, because a floor set too coarse would hide real
  // glitches, one too fine only leaves the loss as it was. Metres, and radians for
  // orientations (a quaternion component's step q resolves about 2q rad, a matrix entry's q
  // rad). 0: unknown, or no such curve.
  double position_resolution = 0;
  double orientation_resolution = 0;
};

// Reads `text` in `format`, or the format detected from the first lines when none is given
// (12 numbers on a line: KITTI). `times` gives KITTI poses their times and must be empty for
// the other formats. Errors are InvalidArgument naming the line number and the column.
absl::StatusOr<TrajectoryFile> ParseTrajectory(FileBytes text,
                                               std::optional<FileFormat> format = std::nullopt,
                                               const FrameTimes& times = {});
inline absl::StatusOr<TrajectoryFile> ParseTrajectory(std::string text,
                                                      std::optional<FileFormat> format = std::nullopt,
                                                      const FrameTimes& times = {}) {
  return ParseTrajectory(FileBytes(std::move(text)), format, times);
}
inline absl::StatusOr<TrajectoryFile> ParseTrajectory(const char* text,
                                                      std::optional<FileFormat> format = std::nullopt,
                                                      const FrameTimes& times = {}) {
  return ParseTrajectory(std::string(text), format, times);
}
absl::StatusOr<TrajectoryFile> ReadTrajectoryFile(const std::string& path,
                                                  std::optional<FileFormat> format = std::nullopt,
                                                  const FrameTimes& times = {});

// A rule for an observed frame's pose (position: 3 values or null; orientation: w, x, y, z or
// null) of finite values: OK, or an error saying what is wrong. The CLI passes the core's
// ValidateFramePose, so that a frame is judged as the service would judge it.
using PoseRule =
    std::function<absl::Status(size_t frame, const double* position, const double* orientation)>;

// Frames whose position or orientation holds a value that is not finite (a tracker's "nan" for
// a lost marker), or that `rule` (when given) refuses (a tracker's 0 0 0 0 quaternion), frames
// of weight 0 left out. With `as_missing` they become missing frames (weight 0: filled by the
// smoothing, and written back with the filled values), and their count is returned; otherwise
// the first is an InvalidArgument naming its line (and column, for a value not finite). A time
// that is not finite is always an error (the frame has no place on the timeline).
//
// Example:
//   absl::StatusOr<int64_t> missing = TakeInvalidFrames(file, /*as_missing=*/true, rule);
absl::StatusOr<int64_t> TakeInvalidFrames(TrajectoryFile& file, bool as_missing,
                                          const PoseRule& rule = nullptr);

// The file again with its pose columns replaced by `position` and `orientation` (sized like the
// file's columns; empty leaves a curve as it was), in the shortest text that reads back to the
// same double; every other byte of a line is kept. WriteTrajectory hands it to `sink` in
// consecutive blocks as they are ready, formatted on every core a few blocks ahead of it
// (memory stays a few blocks); the first error of `sink` ends it. FormatTrajectory returns it.
absl::Status WriteTrajectory(const TrajectoryFile& file, absl::Span<const double> position,
                             absl::Span<const double> orientation,
                             const std::function<absl::Status(absl::string_view)>& sink);
std::string FormatTrajectory(const TrajectoryFile& file, absl::Span<const double> position,
                             absl::Span<const double> orientation);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_TRAJECTORY_FILE_H_
