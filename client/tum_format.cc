// TUM reader/writer: whitespace-separated columns, std::from_chars/to_chars for exact doubles.
#include "client/tum_format.h"

#include <charconv>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace posefair {
namespace {

constexpr const char* kColumns[8] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};

void AppendShortest(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

}  // namespace

absl::StatusOr<TumTrajectory> ParseTum(absl::string_view text) {
  TumTrajectory t;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    if (line.front() == '#') {
      if (t.time.empty()) t.comments.emplace_back(line);
      continue;
    }
    std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t,"), absl::SkipEmpty());
    if (fields.size() != 8) {
      return absl::InvalidArgumentError(absl::StrCat("line ", line_number, ": expected 8 columns (",
                                                     "timestamp tx ty tz qx qy qz qw), found ",
                                                     fields.size()));
    }
    double v[8];
    for (int c = 0; c < 8; ++c) {
      const char* b = fields[c].data();
      const char* e = b + fields[c].size();
      const auto r = std::from_chars(b, e, v[c]);
      if (r.ec != std::errc() || r.ptr != e) {
        return absl::InvalidArgumentError(absl::StrCat("line ", line_number, ", column ",
                                                       kColumns[c], ": '", fields[c],
                                                       "' is not a number"));
      }
    }
    t.time.push_back(v[0]);
    t.time_text.emplace_back(fields[0]);
    t.position.insert(t.position.end(), {v[1], v[2], v[3]});
    t.orientation.insert(t.orientation.end(), {v[7], v[4], v[5], v[6]});
  }
  return t;
}

absl::StatusOr<TumTrajectory> ReadTumFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseTum(ss.str());
}

std::string FormatTum(const TumTrajectory& t) {
  std::string out;
  for (const std::string& c : t.comments) absl::StrAppend(&out, c, "\n");
  for (size_t k = 0; k < t.time.size(); ++k) {
    if (k < t.time_text.size()) {
      out += t.time_text[k];
    } else {
      AppendShortest(out, t.time[k]);
    }
    const double* p = &t.position[3 * k];
    const double* q = &t.orientation[4 * k];
    for (double v : {p[0], p[1], p[2], q[1], q[2], q[3], q[0]}) {
      out += ' ';
      AppendShortest(out, v);
    }
    out += '\n';
  }
  return out;
}

}  // namespace posefair
