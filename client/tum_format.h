// TUM trajectory files ("timestamp tx ty tz qx qy qz qw", scalar last, '#' comments): read
// into packed columns (scalar first) keeping each timestamp's text, and write back.
#ifndef POSEFAIR_CLIENT_TUM_FORMAT_H_
#define POSEFAIR_CLIENT_TUM_FORMAT_H_

#include <string>
#include "absl/strings/string_view.h"
#include <vector>

#include "absl/status/statusor.h"

namespace posefair {

struct TumTrajectory {
  std::vector<double> time;
  std::vector<double> position;     // x, y, z per frame
  std::vector<double> orientation;  // w, x, y, z per frame
  std::vector<std::string> time_text;  // each timestamp exactly as read
  std::vector<std::string> comments;   // comment lines before the first frame, as read
};

// Parses TUM text. Errors are InvalidArgument naming the line number and the column.
absl::StatusOr<TumTrajectory> ParseTum(absl::string_view text);
absl::StatusOr<TumTrajectory> ReadTumFile(const std::string& path);

// Writes timestamps as read and values in the shortest text that reads back to the same
// double, so nothing is lost in a round trip.
std::string FormatTum(const TumTrajectory& trajectory);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_TUM_FORMAT_H_
