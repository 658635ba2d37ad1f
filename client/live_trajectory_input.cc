// Lines as they arrive: read in chunks, split at '\n', each data line parsed after the file's
// first lines so that detection, columns and time units are the whole file's.
#include "client/live_trajectory_input.h"

#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace posefair {

absl::StatusOr<std::optional<std::string>> LiveTrajectoryInput::ReadLine() {
  while (true) {
    const size_t end = buffer_.find('\n', start_);
    if (end != std::string::npos || (at_end_ && start_ < buffer_.size())) {
      const size_t size = end == std::string::npos ? buffer_.size() - start_ : end + 1 - start_;
      std::string line = buffer_.substr(start_, size);
      start_ += size;
      return line;
    }
    if (at_end_) return std::nullopt;
    buffer_.erase(0, start_);  // what is left is a part of one line
    start_ = 0;
    char chunk[1 << 16];
    const ssize_t got = read(fd_, chunk, sizeof chunk);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) return absl::UnavailableError(absl::StrCat("cannot read: ", std::strerror(errno)));
    if (got == 0) at_end_ = true;
    buffer_.append(chunk, static_cast<size_t>(got));
  }
}

absl::Status LiveTrajectoryInput::InInputLines(const absl::Status& status, int64_t line) const {
  absl::string_view message = status.message();
  if (!absl::ConsumePrefix(&message, "line ")) return status;
  const size_t colon = message.find(':');
  int64_t parsed_line = 0;
  if (colon == absl::string_view::npos ||
      !absl::SimpleAtoi(message.substr(0, colon), &parsed_line) || parsed_line != head_lines_ + 1) {
    return status;
  }
  return absl::Status(status.code(), absl::StrCat("line ", line, message.substr(colon)));
}

absl::StatusOr<LiveTrajectoryInput::Line> LiveTrajectoryInput::ParseAfterFirst(
    int64_t number, std::string text) const {
  absl::StatusOr<TrajectoryFile> parsed = ParseTrajectory(absl::StrCat(head_, text), format_);
  if (!parsed.ok()) return InInputLines(parsed.status(), number);
  if (refuse_invalid_) {
    // The rule is told the frame's number in the input, not in the parsed text.
    const PoseRule rule = !rule_ ? PoseRule() : [this](size_t, const double* p, const double* q) {
      return rule_(frames_, p, q);
    };
    if (absl::StatusOr<int64_t> s = TakeInvalidFrames(*parsed, false, rule); !s.ok()) {
      return InInputLines(s.status(), number);
    }
  }
  Line line{number, std::move(text), nullptr};
  if (parsed->time.size() == 2) line.frame = std::make_shared<TrajectoryFile>(*std::move(parsed));
  return line;
}

namespace {

// True when `a` reads its one frame as `b` read its first, in the same columns and units.
bool SameLayout(const TrajectoryFile& a, const TrajectoryFile& b) {
  return a.format == b.format && a.time.size() == 1 && a.time[0] == b.time[0] &&
         a.time_column == b.time_column && a.weight_column == b.weight_column &&
         a.time_unit == b.time_unit &&
         std::equal(a.position_columns, a.position_columns + 3, b.position_columns) &&
         std::equal(a.orientation_columns, a.orientation_columns + 4, b.orientation_columns) &&
         std::equal(a.position.begin(), a.position.end(), b.position.begin(), b.position.end()) &&
         std::equal(a.orientation.begin(), a.orientation.end(), b.orientation.begin(),
                    b.orientation.end()) &&
         a.weight == b.weight;
}

// Lines of a preamble tried before the first data line (a CSV's header is the last).
constexpr int kMostHeadLines = 4;

}  // namespace

void LiveTrajectoryInput::ShortenHead(const TrajectoryFile& first) {
  std::vector<size_t> starts = {0};  // of head_'s lines; the last is the first data line's
  for (size_t at = head_.find('\n'); at + 1 < head_.size(); at = head_.find('\n', at + 1)) {
    starts.push_back(at + 1);
  }
  for (size_t keep = 0; keep < starts.size() - 1 && keep <= kMostHeadLines; ++keep) {
    const size_t from = starts[starts.size() - 1 - keep];
    const absl::StatusOr<TrajectoryFile> read = ParseTrajectory(head_.substr(from), format_);
    if (read.ok() && SameLayout(*read, first)) {
      head_.erase(0, from);
      head_lines_ = static_cast<int64_t>(keep) + 1;
      return;
    }
  }
}

absl::StatusOr<std::optional<LiveTrajectoryInput::Line>> LiveTrajectoryInput::Next() {
  if (!error_.ok()) return error_;
  absl::StatusOr<std::optional<std::string>> text = ReadLine();
  if (!text.ok()) return error_ = text.status();
  if (!*text) return std::nullopt;
  const int64_t number = ++lines_read_;
  if (have_first_) return Taken(ParseAfterFirst(number, **std::move(text)));
  // Before the first data line: the lines so far are parsed as a whole file would be.
  std::string head = absl::StrCat(head_, **text);
  absl::StatusOr<TrajectoryFile> parsed = ParseTrajectory(head, format_);
  if (!parsed.ok()) {
    // KITTI poses read only with times from elsewhere, which a live input does not have.
    FrameTimes at_any_rate;
    at_any_rate.rate_hz = 1;
    absl::StatusOr<TrajectoryFile> kitti = ParseTrajectory(head, format_, at_any_rate);
    if (kitti.ok() && kitti->format == FileFormat::kKitti) {
      return error_ = absl::InvalidArgumentError(absl::StrCat(
                 "line ", number, ": KITTI poses carry no times; a live input needs a format ",
                 "with a time on each line (TUM, EuRoC, CSV)"));
    }
    return error_ = parsed.status();
  }
  head_ = std::move(head);
  ++head_lines_;
  if (parsed->time.empty()) return Line{number, **std::move(text), nullptr};
  have_first_ = true;
  format_ = parsed->format;
  if (head_.back() != '\n') head_ += '\n';  // the input's last line: nothing follows it
  ShortenHead(*parsed);
  return Taken(ParseAfterFirst(number, **std::move(text)));
}

absl::StatusOr<std::optional<LiveTrajectoryInput::Line>> LiveTrajectoryInput::Taken(
    absl::StatusOr<Line> line) {
  if (!line.ok()) return error_ = line.status();
  if (line->frame) ++frames_;
  return *std::move(line);
}

std::string LiveTrajectoryInput::Format(const Line& line, const double* position,
                                        const double* orientation) {
  const TrajectoryFile& f = *line.frame;
  std::vector<double> p, q;
  if (position != nullptr && !f.position.empty()) {
    p = f.position;
    std::copy_n(position, 3, &p[3]);
  }
  if (orientation != nullptr && !f.orientation.empty()) {
    q = f.orientation;
    std::copy_n(orientation, 4, &q[4]);
  }
  const std::string all = FormatTrajectory(f, p, q);
  // The last line: after the '\n' before its own (when it has one).
  const size_t search = all.size() >= 2 && all.back() == '\n' ? all.size() - 2 : all.size();
  const size_t before = all.rfind('\n', search);
  return all.substr(before == std::string::npos ? 0 : before + 1);
}

}  // namespace posefair
