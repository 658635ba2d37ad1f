// A tracker's lines read as they arrive (a pipe, a FIFO, a terminal) for `posefair stream`:
// each data line parsed in the layout its file's first lines set, and written back the same way.
#ifndef POSEFAIR_CLIENT_LIVE_TRAJECTORY_INPUT_H_
#define POSEFAIR_CLIENT_LIVE_TRAJECTORY_INPUT_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "absl/status/statusor.h"
#include "client/trajectory_file.h"

namespace posefair {

// Reads a trajectory file as it is written: every line once it is whole (or at the end of the
// input), without waiting for the rest. The lines before the first data line (comments, a CSV
// header) set the format and the columns, as ParseTrajectory detects them from a whole file; a
// data line is then parsed together with them and the first data line, so its time means what
// it means in the whole file (EuRoC's nanoseconds after the first frame, a CSV's unit).
// KITTI poses have no times of their own and are refused.
//
// Example:
//   LiveTrajectoryInput in(STDIN_FILENO, std::nullopt, /*refuse_invalid=*/true);
//   while (true) {
//     absl::StatusOr<std::optional<LiveTrajectoryInput::Line>> line = in.Next();
//     if (!line.ok() || !*line) break;  // an error names the line; nullopt: the end
//     if ((*line)->frame) { /* send it; later: in.Format(**line, p, q) */ }
//   }
class LiveTrajectoryInput {
 public:
  // Reads `fd` (not owned, blocking reads). `format`: as --format, else detected. With
  // `refuse_invalid` a value that is not finite, or a pose `rule` refuses, is an error naming
  // its line, as TakeInvalidFrames gives it; else such frames are returned for the service to
  // judge.
  LiveTrajectoryInput(int fd, std::optional<FileFormat> format, bool refuse_invalid,
                      PoseRule rule = nullptr)
      : fd_(fd), format_(format), refuse_invalid_(refuse_invalid), rule_(std::move(rule)) {}

  // One line of the input.
  struct Line {
    int64_t number = 0;  // 1-based
    std::string text;    // as read, with its '\n' when it had one
    // A data line: the line parsed after the file's first lines, its frame last (frame 1; frame
    // 0 is the first data line). Null for other lines (comments, blank lines, the header).
    std::shared_ptr<const TrajectoryFile> frame;
  };

  // The next line, or nullopt at the end of the input. Errors are InvalidArgument naming the
  // line ("line 12: ...") or the read's failure; after one, Next returns it again.
  absl::StatusOr<std::optional<Line>> Next();

  // A data line's text with its pose replaced by position (3, or null) and orientation (4, or
  // null), every other byte kept, as WriteTrajectory writes it.
  static std::string Format(const Line& line, const double* position, const double* orientation);

 private:
  // The next whole line read (with its '\n'), or the last one unterminated; nullopt at the end.
  absl::StatusOr<std::optional<std::string>> ReadLine();
  // What Next returns of a parsed line: an error kept, a frame counted.
  absl::StatusOr<std::optional<Line>> Taken(absl::StatusOr<Line> line);
  // A line after the first data line, parsed with the lines before it.
  absl::StatusOr<Line> ParseAfterFirst(int64_t number, std::string text) const;
  // Drops the lines before the first data line that its reading does not need (comments), so
  // that a long preamble is not parsed again with every line. `first`: head_ as read.
  void ShortenHead(const TrajectoryFile& first);
  // `status` with its line number in the parsed text (1-based) changed to the input's.
  absl::Status InInputLines(const absl::Status& status, int64_t line) const;

  int fd_;
  std::optional<FileFormat> format_;
  bool refuse_invalid_;
  PoseRule rule_;
  std::string buffer_;  // read; returned up to start_
  size_t start_ = 0;
  bool at_end_ = false;
  int64_t lines_read_ = 0;
  int64_t frames_ = 0;  // data lines returned
  absl::Status error_;
  // The lines before the first data line and, once found, it; then only those of them its
  // reading needs (ShortenHead) and it.
  std::string head_;
  int64_t head_lines_ = 0;  // their count
  bool have_first_ = false;
};

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_LIVE_TRAJECTORY_INPUT_H_
