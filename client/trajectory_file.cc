// One reader and writer for the four formats: TUM, EuRoC and CSV differ only in separator,
// header, column map and the unit of time; KITTI holds a rotation matrix and no time.
#include "client/trajectory_file.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "client/file_io.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/kitti_pose.h"
#include "client/parallel_for.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

bool Whitespace(FileFormat format) {
  return format == FileFormat::kTum || format == FileFormat::kKitti;
}

// A data line's fields into `out` (cleared first): TUM and KITTI split the trimmed line at runs
// of spaces and tabs, CSV and EuRoC the line at every comma. No allocation once `out` has grown.
void SplitFields(absl::string_view line, FileFormat format, std::vector<absl::string_view>& out) {
  out.clear();
  if (!Whitespace(format)) {
    for (size_t begin = 0;;) {
      const size_t comma = line.find(',', begin);
      out.push_back(line.substr(begin, comma == absl::string_view::npos ? comma : comma - begin));
      if (comma == absl::string_view::npos) return;
      begin = comma + 1;
    }
  }
  line = absl::StripAsciiWhitespace(line);
  const char* p = line.data();
  const char* const end = p + line.size();
  while (p < end) {
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    const char* begin = p;
    while (p < end && *p != ' ' && *p != '\t') ++p;
    if (p > begin) out.emplace_back(begin, static_cast<size_t>(p - begin));
  }
}

template <typename T>  // double or int64_t
bool ParseNumber(absl::string_view field, T& out) {
  field = absl::StripAsciiWhitespace(field);
  const char* b = field.data();
  const char* e = b + field.size();
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && !field.empty();
}

// The step of the last printed digit of a decimal number: 10^(exponent - decimals), e.g.
// 1e-6 for "0.123456" and "1.5e-3" -> 1e-4; infinity (no information) for an integer such as
// "1", which an exact value prints as whatever the writer's precision. Needs a text that parsed
// as a number.
double PrintedStep(absl::string_view field) {
  field = absl::StripAsciiWhitespace(field);
  size_t dot = absl::string_view::npos, e = absl::string_view::npos;
  for (size_t i = 0; i < field.size() && e == absl::string_view::npos; ++i) {
    if (field[i] == '.') dot = i;
    if (field[i] == 'e' || field[i] == 'E') e = i;
  }
  if (dot == absl::string_view::npos && e == absl::string_view::npos) {
    return std::numeric_limits<double>::infinity();
  }
  int exponent = 0;
  if (e != absl::string_view::npos) {
    absl::string_view rest = field.substr(e + 1);
    if (!rest.empty() && rest[0] == '+') rest.remove_prefix(1);
    std::from_chars(rest.data(), rest.data() + rest.size(), exponent);
  }
  const size_t mantissa = e == absl::string_view::npos ? field.size() : e;
  const int decimals = dot == absl::string_view::npos ? 0 : static_cast<int>(mantissa - dot - 1);
  // Powers of ten a printed number has (10^-30 .. 10^30) from a table; others by pow.
  static const auto* const kPowers = [] {
    auto* table = new std::array<double, 61>;
    for (int k = -30; k <= 30; ++k) (*table)[k + 30] = std::pow(10.0, k);
    return table;
  }();
  const int k = exponent - decimals;
  return k >= -30 && k <= 30 ? (*kPowers)[k + 30] : std::pow(10.0, k);
}

// Column names of a CSV header, trimmed, unquoted (R and spreadsheets quote them) and
// lower-cased.
std::vector<std::string> HeaderNames(absl::string_view header) {
  std::vector<std::string> names = absl::StrSplit(header, ',');
  for (std::string& n : names) {
    n = absl::AsciiStrToLower(absl::StripAsciiWhitespace(n));
    if (!n.empty() && n[0] == '#') n = std::string(absl::StripAsciiWhitespace(n.substr(1)));
    if (n.size() >= 2 && n.front() == '"' && n.back() == '"') n = n.substr(1, n.size() - 2);
  }
  return names;
}

int Find(const std::vector<std::string>& names, std::initializer_list<std::string> wanted) {
  for (const std::string& w : wanted) {
    for (size_t i = 0; i < names.size(); ++i) {
      // The name alone, or followed by a unit or a comment: "x [m]", "time(s)".
      const absl::string_view rest =
          absl::StartsWith(names[i], w) ? absl::string_view(names[i]).substr(w.size()) : "-";
      if (rest.empty() || rest[0] == ' ' || rest[0] == '[' || rest[0] == '(') {
        return static_cast<int>(i);
      }
    }
  }
  return -1;
}

absl::Status LineError(int line, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("line ", line, ": ", what));
}

// The byte exchange of a semicolon CSV (TrajectoryFile::separator): file -> CSV, or back.
std::array<char, 256> Exchange(char decimal_mark, bool back) {
  std::array<char, 256> table;
  for (int c = 0; c < 256; ++c) table[c] = static_cast<char>(c);
  // ';' -> ',' and ',' -> the decimal mark ('.'), and when that is ',': '.' -> ';'.
  const char from[3] = {';', ',', '.'};
  const char to[3] = {',', decimal_mark == ',' ? '.' : ';', decimal_mark == ',' ? ';' : '.'};
  for (int i = 0; i < 3; ++i) {
    table[static_cast<unsigned char>(back ? to[i] : from[i])] = back ? from[i] : to[i];
  }
  return table;
}

void ExchangeBytes(const std::array<char, 256>& table, char* begin, char* end) {
  for (char* p = begin; p < end; ++p) *p = table[static_cast<unsigned char>(*p)];
}

// The decimal mark of a data line's numbers separated by ';': the one more of its fields are
// written with (digits around one ',' or one '.').
char DecimalMark(absl::string_view line) {
  int commas = 0, points = 0;
  for (absl::string_view field : absl::StrSplit(line, ';')) {
    field = absl::StripAsciiWhitespace(field);
    if (!field.empty() && (field[0] == '-' || field[0] == '+')) field.remove_prefix(1);
    const size_t mark = field.find_first_of(",.");
    if (mark == absl::string_view::npos || mark == 0 || mark + 1 == field.size()) continue;
    bool digits = true;
    for (size_t i = 0; i < field.size() && digits; ++i) {
      digits = i == mark || absl::ascii_isdigit(static_cast<unsigned char>(field[i]));
    }
    if (digits) ++(field[mark] == ',' ? commas : points);
  }
  return commas > points ? ',' : '.';
}

// The decimal mark of a table separated by semicolons (its first line that is not a comment
// has ';' and no ','), read off its first data line; nullopt for other files.
std::optional<char> SemicolonTable(absl::string_view text) {
  bool header = false;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || (!header && line[0] == '#')) continue;
    if (header) return DecimalMark(line);
    if (!absl::StrContains(line, ";") || absl::StrContains(line, ",")) return std::nullopt;
    header = true;
  }
  return header ? std::optional<char>('.') : std::nullopt;
}

// `status` with the field it quotes ('...') in the file's own marks (separator, decimal_mark).
absl::Status InFileMarks(const TrajectoryFile& f, const absl::Status& status) {
  if (f.separator == ',') return status;
  std::string message(status.message());
  const size_t open = message.find('\'');
  const size_t close = open == std::string::npos ? open : message.find('\'', open + 1);
  if (close == std::string::npos) return status;
  ExchangeBytes(Exchange(f.decimal_mark, true), &message[open + 1], &message[close]);
  return absl::Status(status.code(), message);
}

// The format of a text by its first line that is not a comment.
FileFormat Detect(absl::string_view text) {
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    if (absl::StrContains(line, "p_RS_R_x")) return FileFormat::kEuroc;
    if (line[0] == '#') continue;
    if (absl::StrContains(line, ",")) return FileFormat::kCsv;
    const std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    return fields.size() == kKittiFields ? FileFormat::kKitti : FileFormat::kTum;
  }
  return FileFormat::kTum;
}

}  // namespace

absl::StatusOr<FileFormat> FormatFromName(absl::string_view name) {
  if (name == "tum") return FileFormat::kTum;
  if (name == "euroc") return FileFormat::kEuroc;
  if (name == "csv") return FileFormat::kCsv;
  if (name == "kitti") return FileFormat::kKitti;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown format '", name, "' (use tum, euroc, csv or kitti)"));
}

namespace {

// TUM's fixed columns: timestamp tx ty tz qx qy qz qw (the orientation read scalar first).
void SetTumColumns(TrajectoryFile& f) {
  f.time_column = 0;
  f.position_columns[0] = 1, f.position_columns[1] = 2, f.position_columns[2] = 3;
  f.orientation_columns[0] = 7, f.orientation_columns[1] = 4;
  f.orientation_columns[2] = 5, f.orientation_columns[3] = 6;
}

// Seconds per nanosecond: EuRoC's unit, and the one read as integers (ReadTime).
constexpr double kNanosecond = 1e-9;

// The unit of a time column named `name` ("timestamp [ns]", "time (ms)"): seconds per unit, 1
// when the name gives none, 0 for a unit posefair does not read.
double TimeUnit(absl::string_view name) {
  const size_t open = name.find_first_of("[(");
  if (open == absl::string_view::npos) return 1;
  absl::string_view unit = name.substr(open + 1);
  if (!absl::ConsumeSuffix(&unit, name[open] == '[' ? "]" : ")")) return 0;
  unit = absl::StripAsciiWhitespace(unit);
  if (unit == "s" || unit == "sec" || unit == "seconds") return 1;
  if (unit == "ms") return 1e-3;
  if (unit == "us" || unit == "\xC2\xB5s" || unit == "\xCE\xBCs") return 1e-6;  // us, µs, μs
  if (unit == "ns") return kNanosecond;
  return 0;
}

// The header of a CSV or EuRoC file (EuRoC's starts with '#', a plain CSV's is its first
// line): the column map and the number of columns every data line must have.
absl::Status ReadHeader(absl::string_view stripped, int line_number, TrajectoryFile& f,
                        size_t& width) {
  const std::vector<std::string> names = HeaderNames(stripped);
  f.time_column = Find(names, {"timestamp", "time", "t"});
  const bool euroc = f.format == FileFormat::kEuroc;
  // A curve's columns by the first of their names the header has: x, or TUM's tx, or pos_x /
  // position_x; qw, or q_w / quat_w / orientation_w (and so on for each axis).
  static constexpr const char* kAxes = "xyz";
  static constexpr const char* kQuaternion = "wxyz";
  for (int c = 0; c < 3; ++c) {
    const std::string a(1, kAxes[c]);
    f.position_columns[c] = euroc ? Find(names, {"p_rs_r_" + a})
                                  : Find(names, {a, "t" + a, "pos_" + a, "position_" + a});
  }
  for (int c = 0; c < 4; ++c) {
    const std::string a(1, kQuaternion[c]);
    f.orientation_columns[c] =
        euroc ? Find(names, {"q_rs_" + a})
              : Find(names, {"q" + a, "q_" + a, "quat_" + a, "orientation_" + a});
  }
  if (!euroc) f.weight_column = Find(names, {"weight", "confidence"});
  if (f.time_column < 0) {
    return LineError(line_number, "the header names no time column (time, t or timestamp)");
  }
  f.time_unit = euroc ? kNanosecond : TimeUnit(names[f.time_column]);
  if (f.time_unit == 0) {
    return LineError(line_number, absl::StrCat("the time column '", names[f.time_column],
                                               "' is in a unit posefair does not read (s, ms, "
                                               "us or ns)"));
  }
  const int p =
      (f.position_columns[0] >= 0) + (f.position_columns[1] >= 0) + (f.position_columns[2] >= 0);
  const int q = (f.orientation_columns[0] >= 0) + (f.orientation_columns[1] >= 0) +
                (f.orientation_columns[2] >= 0) + (f.orientation_columns[3] >= 0);
  if ((p != 0 && p != 3) || (q != 0 && q != 4) || p + q == 0) {
    return LineError(line_number,
                     "the header needs x,y,z (or tx,ty,tz, pos_x,...) and/or qw,qx,qy,qz (or "
                     "q_w,..., quat_w,...), all of a group or none");
  }
  if (p == 0) f.position_columns[0] = -1;
  if (q == 0) f.orientation_columns[0] = -1;
  width = names.size();
  return absl::OkStatus();
}

// A data line's time: seconds, or EuRoC's integer nanoseconds relative to the first frame
// (`first_ns`, set by the first line) so that epoch times keep their resolution; other units
// than seconds (TrajectoryFile::time_unit) likewise relative to the first (`first_stamp`).
absl::Status ReadTime(absl::string_view text, int line_number, double unit,
                      std::optional<int64_t>& first_ns, std::optional<double>& first_stamp,
                      double& time) {
  if (unit == kNanosecond) {
    int64_t ns;
    if (!ParseNumber(text, ns)) {
      return LineError(line_number, absl::StrCat("column timestamp: '", text,
                                                 "' is not an integer of nanoseconds"));
    }
    if (!first_ns) first_ns = ns;
    time = static_cast<double>(ns - *first_ns) * kNanosecond;
    return absl::OkStatus();
  }
  if (!ParseNumber(text, time)) {
    return LineError(line_number, absl::StrCat("column timestamp: '", text, "' is not a number"));
  }
  if (unit != 1) {
    if (!first_stamp) first_stamp = time;
    time = (time - *first_stamp) * unit;
  }
  return absl::OkStatus();
}

// `count` numbers from the line's `columns` (none when columns[0] < 0) appended to `to`; an
// error names the column by `names`.
// Keeps in `step` the finest printed step of a column so far; a value of 0 tells nothing.
void NoteStep(double value, absl::string_view text, double& step) {
  if (value != 0) step = std::min(step, PrintedStep(text));
}

// The finest printed step of each column so far is kept in `step` (count entries).
using Fields = absl::Span<const absl::string_view>;

// A pose value the file leaves out: an empty field, or NA (pandas, R and trackers' exports mark
// a lost marker so). It reads as NaN, as "nan" does; TakeInvalidFrames names it or takes the
// frame as missing.
bool NoValue(absl::string_view field) {
  field = absl::StripAsciiWhitespace(field);
  return field.empty() || absl::EqualsIgnoreCase(field, "na") ||
         absl::EqualsIgnoreCase(field, "n/a");
}

absl::Status ReadColumns(Fields fields, int line_number,
                         const int* columns, int count, const char* const* names,
                         double* to, double* step) {
  if (columns[0] < 0) return absl::OkStatus();
  for (int c = 0; c < count; ++c) {
    double v;
    if (NoValue(fields[columns[c]])) {
      to[c] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    if (!ParseNumber(fields[columns[c]], v)) {
      return LineError(line_number, absl::StrCat("column ", names[c], ": '", fields[columns[c]],
                                                 "' is not a number"));
    }
    to[c] = v;
    NoteStep(v, fields[columns[c]], step[c]);
  }
  return absl::OkStatus();
}

// A curve's resolution from its columns' finest steps (see TrajectoryFile): the finest of
// them, so a column that happens to print few digits (an identity's "1") cannot coarsen it; a
// column that only printed zeros says nothing and is left out.
double CurveResolution(const double* step, int count, double scale) {
  double finest = std::numeric_limits<double>::infinity();
  for (int c = 0; c < count; ++c) finest = std::min(finest, step[c]);
  return std::isfinite(finest) ? scale * finest : 0;
}

// What a parse carries from line to line.
struct ParseState {
  size_t width = 0;                // fields every data line must have
  std::optional<int64_t> first_ns;  // the first stamp in nanoseconds, once read
  std::optional<double> first_stamp;  // in another unit than seconds or nanoseconds
  double position_step[3];         // finest printed step per position column
  double orientation_step[9];      // per quaternion column, or per KITTI rotation entry
  ParseState() {
    std::fill_n(position_step, 3, std::numeric_limits<double>::infinity());
    std::fill_n(orientation_step, 9, std::numeric_limits<double>::infinity());
  }
};

// Where one data line's values go: its frame's entries of the file's columns (null where the
// file has no such column).
struct Slot {
  double* time;
  double* position;
  double* orientation;
  double* weight;
};

// A KITTI line's pose: the translation column and the rotation matrix as a quaternion.
// A KITTI line's fields by name, in order.
constexpr const char* kKittiNames[kKittiFields] = {"r11", "r12", "r13", "tx",  "r21", "r22",
                                                   "r23", "ty",  "r31", "r32", "r33", "tz"};

absl::Status ReadKittiPose(Fields fields, int line_number, ParseState& state, const Slot& slot) {
  double v[kKittiFields];
  for (int c = 0; c < kKittiFields; ++c) {
    if (!ParseNumber(fields[c], v[c])) {
      return LineError(line_number,
                       absl::StrCat("column ", kKittiNames[c], ": '", fields[c], "' is not a number"));
    }
  }
  double r[9];
  for (int c = 0; c < 9; ++c) {
    r[c] = v[kKittiRotationFields[c]];
    NoteStep(r[c], fields[kKittiRotationFields[c]], state.orientation_step[c]);
  }
  for (int c = 0; c < 3; ++c) {
    const double t = v[kKittiTranslationFields[c]];
    slot.position[c] = t;
    NoteStep(t, fields[kKittiTranslationFields[c]], state.position_step[c]);
  }
  // A rotation with a value that is not finite (a lost pose) has no nearest rotation: its
  // quaternion is NaN, for TakeInvalidFrames to name or take as missing.
  if (!std::all_of(r, r + 9, [](double x) { return std::isfinite(x); })) {
    std::fill_n(slot.orientation, 4, std::numeric_limits<double>::quiet_NaN());
    return absl::OkStatus();
  }
  if (absl::Status s = QuaternionFromRotationMatrix(r, slot.orientation); !s.ok()) {
    return LineError(line_number, std::string(s.message()));
  }
  return absl::OkStatus();
}

// The names errors give a frame's pose values: x, y, z, qw, qx, qy, qz (TUM's tx, ty, tz).
const char* const* PoseColumnNames(FileFormat format) {
  static const char* const kTum[] = {"tx", "ty", "tz", "qw", "qx", "qy", "qz"};
  static const char* const kOthers[] = {"x", "y", "z", "qw", "qx", "qy", "qz"};
  return format == FileFormat::kTum || format == FileFormat::kKitti ? kTum : kOthers;
}

// One data line's fields into the columns of `f`.
absl::Status ReadDataLine(Fields fields, int line_number, const TrajectoryFile& f,
                          ParseState& state, const Slot& slot) {
  if (fields.size() != state.width) {
    return LineError(line_number, absl::StrCat("expected ", state.width, " columns, found ",
                                               fields.size()));
  }
  if (f.format == FileFormat::kKitti) return ReadKittiPose(fields, line_number, state, slot);
  RETURN_IF_ERROR(
      ReadTime(fields[f.time_column], line_number, f.time_unit, state.first_ns, state.first_stamp,
               *slot.time));
  const char* const* names = PoseColumnNames(f.format);
  RETURN_IF_ERROR(ReadColumns(fields, line_number, f.position_columns, 3, names, slot.position,
                              state.position_step));
  if (f.weight_column >= 0) {
    const absl::string_view text = fields[f.weight_column];
    double& w = *slot.weight;
    if (!ParseNumber(text, w) || !(w >= 0) || !std::isfinite(w)) {
      return LineError(line_number, absl::StrCat("column weight: '", text,
                                                 "' is not a number >= 0"));
    }
  }
  return ReadColumns(fields, line_number, f.orientation_columns, 4, names + 3,
                     slot.orientation, state.orientation_step);
}

bool DataLine(absl::string_view line) {
  const absl::string_view stripped = absl::StripAsciiWhitespace(line);
  return !stripped.empty() && stripped[0] != '#';
}

bool HasPosition(const TrajectoryFile& f) {
  return f.position_columns[0] >= 0 || f.format == FileFormat::kKitti;
}
bool HasOrientation(const TrajectoryFile& f) {
  return f.orientation_columns[0] >= 0 || f.format == FileFormat::kKitti;
}

// Frame k's slot in the file's columns.
Slot SlotOf(TrajectoryFile& f, size_t k) {
  return Slot{f.format == FileFormat::kKitti ? nullptr : &f.time[k],
              HasPosition(f) ? &f.position[3 * k] : nullptr,
              HasOrientation(f) ? &f.orientation[4 * k] : nullptr,
              f.weight_column >= 0 ? &f.weight[k] : nullptr};
}

// A run of whole lines of the text parsed on its own thread: counted first, then read into
// the columns from its first line and frame on.
struct Part {
  size_t begin = 0, end = 0;   // bytes of the text
  size_t lines = 0, frames = 0;
  size_t first_line = 0, first_frame = 0;
  ParseState state;
  absl::Status status;
};

// Calls `line(begin, size)` for each line of text[begin, end) (the '\n' left out) until it
// returns false.
template <typename Line>
void ForEachLine(absl::string_view text, size_t begin, size_t end, Line line) {
  while (begin < end) {
    const size_t newline = std::min(text.find('\n', begin), end);
    if (!line(begin, newline - begin)) return;
    begin = newline + 1;
  }
}

void CountPart(absl::string_view text, Part& part) {
  ForEachLine(text, part.begin, part.end, [&](size_t b, size_t size) {
    ++part.lines;
    part.frames += DataLine(text.substr(b, size));
    return true;
  });
}

void ReadPart(absl::string_view text, TrajectoryFile& f, Part& part) {
  std::vector<absl::string_view> fields;
  size_t line = part.first_line, frame = part.first_frame;
  ForEachLine(text, part.begin, part.end, [&](size_t b, size_t size) {
    TrajectoryFile::Line& l = f.lines[line];
    l = TrajectoryFile::Line{b, false};
    const int number = static_cast<int>(++line);
    if (!DataLine(text.substr(b, size))) return true;
    SplitFields(text.substr(b, size), f.format, fields);
    part.status = ReadDataLine(fields, number, f, part.state, SlotOf(f, frame++));
    l.data = part.status.ok();
    return part.status.ok();
  });
}

// The lines after the first data line (from byte `begin`; lines and frames after those in `f`
// and its first frame), parsed on every core, one part each; the column steps merged into
// `state`. The first error by line wins.
absl::Status ReadRest(TrajectoryFile& f, size_t begin, ParseState& state) {
  const absl::string_view text = f.text.view();
  const int64_t bytes = static_cast<int64_t>(text.size() - begin);
  std::vector<Part> parts(static_cast<size_t>(ParallelParts(bytes, int64_t{1} << 20)));
  for (size_t p = 0; p < parts.size(); ++p) {
    size_t b = begin + static_cast<size_t>(bytes * static_cast<int64_t>(p) /
                                           static_cast<int64_t>(parts.size()));
    if (p > 0) {  // the start of the line that holds byte b
      const size_t newline = text.find('\n', b - 1);
      b = newline == absl::string_view::npos ? text.size() : newline + 1;
    }
    parts[p].begin = p > 0 ? std::max(b, parts[p - 1].begin) : begin;
    if (p > 0) parts[p - 1].end = parts[p].begin;
  }
  parts.back().end = text.size();
  const int64_t n = static_cast<int64_t>(parts.size());
  // ParallelParts(n, 1) is n here: one part a thread.
  ParallelForParts(n, [&](int64_t p, int64_t, int64_t) { CountPart(text, parts[p]); }, 1);
  size_t lines = f.lines.size(), frames = 1;
  for (Part& part : parts) {
    part.first_line = lines, part.first_frame = frames;
    lines += part.lines, frames += part.frames;
    part.state = state;
  }
  f.lines.resize(lines);
  if (f.format != FileFormat::kKitti) f.time.resize(frames);
  if (HasPosition(f)) f.position.resize(3 * frames);
  if (HasOrientation(f)) f.orientation.resize(4 * frames);
  if (f.weight_column >= 0) f.weight.resize(frames);
  ParallelForParts(n, [&](int64_t p, int64_t, int64_t) { ReadPart(text, f, parts[p]); }, 1);
  for (const Part& part : parts) {
    RETURN_IF_ERROR(part.status);
    for (int c = 0; c < 3; ++c) {
      state.position_step[c] = std::min(state.position_step[c], part.state.position_step[c]);
    }
    for (int c = 0; c < 9; ++c) {
      state.orientation_step[c] =
          std::min(state.orientation_step[c], part.state.orientation_step[c]);
    }
  }
  return absl::OkStatus();
}

// KITTI's times: one per pose line from the times file, or from the rate.
absl::Status AssignKittiTimes(const FrameTimes& times, TrajectoryFile& f) {
  const size_t frames = f.position.size() / 3;
  if (!times.seconds.empty()) {
    if (times.seconds.size() != frames) {
      return absl::InvalidArgumentError(absl::StrCat("the times file has ", times.seconds.size(),
                                                     " times for ", frames, " poses"));
    }
    f.time = times.seconds;
    return absl::OkStatus();
  }
  if (!(times.rate_hz > 0) || !std::isfinite(times.rate_hz)) {
    return absl::InvalidArgumentError(
        "KITTI poses carry no times: give a times file (--times FILE) or a rate (--rate HZ)");
  }
  f.time.resize(frames);
  for (size_t k = 0; k < frames; ++k) f.time[k] = static_cast<double>(k) / times.rate_hz;
  return absl::OkStatus();
}

}  // namespace

namespace {

// f.format (`format`, or detected from the text after `start`), and a semicolon table's bytes
// exchanged (TrajectoryFile::separator). A skeleton is refused by name.
absl::Status TakeFormat(TrajectoryFile& f, size_t start, std::optional<FileFormat> format) {
  // A skeleton that reached here unrecognised: a pipe, whose first bytes are not sniffed.
  const absl::string_view head = f.text.view().substr(start, 9);
  if (!format && (head == "HIERARCHY" || absl::StartsWith(head, "glTF"))) {
    return absl::InvalidArgumentError(absl::StrCat(
        "line 1: a ", head == "HIERARCHY" ? "BVH" : "GLB",
        " skeleton; one read from a pipe needs --format ", head == "HIERARCHY" ? "bvh" : "gltf"));
  }
  if (!format || *format == FileFormat::kCsv) {
    if (const std::optional<char> mark = SemicolonTable(f.text.view().substr(start))) {
      std::string csv(f.text.view());
      ExchangeBytes(Exchange(*mark, false), csv.data(), csv.data() + csv.size());
      f.text = FileBytes(std::move(csv));
      f.separator = ';';
      f.decimal_mark = *mark;
    }
  }
  f.format = format ? *format : Detect(f.text.view().substr(start));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TrajectoryFile> ParseTrajectory(FileBytes text, std::optional<FileFormat> format,
                                               const FrameTimes& times) {
  TrajectoryFile f;
  f.text = std::move(text);
  // A UTF-8 byte-order mark (spreadsheets write one) is no part of the first line; the writer
  // puts it back (FormatLines).
  const size_t start = ByteOrderMarkSize(f.text.view());
  RETURN_IF_ERROR(TakeFormat(f, start, format));
  ParseState state;
  if (f.format == FileFormat::kTum) SetTumColumns(f), state.width = 8;
  if (f.format == FileFormat::kKitti) state.width = kKittiFields;
  if (f.format != FileFormat::kKitti && (!times.seconds.empty() || times.rate_hz != 0)) {
    return absl::InvalidArgumentError(
        "times from a file or a rate are for KITTI poses; this file has its own timestamps");
  }
  // Up to the first data line in order (the header, EuRoC's first stamp), the rest in parallel.
  bool header_seen = Whitespace(f.format);
  const absl::string_view all = f.text.view();
  std::vector<absl::string_view> fields;
  double first[9];  // the first frame's values until the columns are sized
  const Slot first_slot{&first[0], &first[1], &first[4], &first[8]};
  absl::Status status;
  ForEachLine(all, start, all.size(), [&](size_t begin, size_t size) {
    const int line_number = static_cast<int>(f.lines.size()) + 1;
    f.lines.push_back(TrajectoryFile::Line{begin, false});
    const absl::string_view line_text = all.substr(begin, size);
    const absl::string_view stripped = absl::StripAsciiWhitespace(line_text);
    // A CSV's comments before its header: '#' lines with no comma (a header may start with '#').
    const bool comment = f.format == FileFormat::kCsv && absl::StartsWith(stripped, "#") &&
                         !absl::StrContains(stripped, ",");
    if (!header_seen && !stripped.empty() && !comment) {
      status = ReadHeader(stripped, line_number, f, state.width);
      header_seen = true;
      return status.ok();
    }
    if (!DataLine(line_text)) return true;
    SplitFields(line_text, f.format, fields);
    status = ReadDataLine(fields, line_number, f, state, first_slot);
    if (!status.ok()) return false;
    f.lines.back().data = true;
    status = ReadRest(f, std::min(begin + size + 1, all.size()), state);
    if (!status.ok()) return false;
    const Slot slot = SlotOf(f, 0);
    if (slot.time) *slot.time = first[0];
    if (slot.position) std::copy_n(&first[1], 3, slot.position);
    if (slot.orientation) std::copy_n(&first[4], 4, slot.orientation);
    if (slot.weight) *slot.weight = first[8];
    return false;  // ReadRest read the rest
  });
  if (!status.ok()) return InFileMarks(f, status);
  if (!header_seen) return absl::InvalidArgumentError("no header line");
  if (f.format == FileFormat::kKitti) RETURN_IF_ERROR(AssignKittiTimes(times, f));
  f.position_resolution = CurveResolution(state.position_step, 3, 1.0);
  // A quaternion component's step q resolves 2q rad; a rotation matrix entry's step q, q rad.
  f.orientation_resolution = f.format == FileFormat::kKitti
                                 ? CurveResolution(state.orientation_step, 9, 1.0)
                                 : CurveResolution(state.orientation_step, 4, 2.0);
  return f;
}

std::vector<absl::string_view> TrajectoryFile::Fields(size_t i) const {
  std::vector<absl::string_view> fields;
  SplitFields(LineText(i), format, fields);
  return fields;
}

absl::StatusOr<TrajectoryFile> ReadTrajectoryFile(const std::string& path,
                                                  std::optional<FileFormat> format,
                                                  const FrameTimes& times) {
  absl::StatusOr<FileBytes> bytes = FileBytes::Read(path);
  if (!bytes.ok()) return bytes.status();
  return ParseTrajectory(*std::move(bytes), format, times);
}

// After an error about a frame the option would take as missing.
constexpr char kAsMissingHint[] = " (--invalid-as-missing takes such frames as missing)";

namespace {

// The error for line `line` (0-based) whose value `bad` is not finite (0-2 position, 3-6 the
// quaternion, 7 the time): the column and its text, for KITTI the matrix entry.
absl::Status NotFiniteError(const TrajectoryFile& f, size_t line, int bad) {
  const std::vector<absl::string_view> fields = f.Fields(line);
  int column = bad == 7  ? f.time_column
               : bad < 3 ? (f.format == FileFormat::kKitti ? kKittiTranslationFields[bad]
                                                          : f.position_columns[bad])
                         : f.orientation_columns[bad - 3];
  const char* name = bad == 7 ? "time" : PoseColumnNames(f.format)[bad];
  if (f.format == FileFormat::kKitti && bad >= 3 && bad < 7) {
    // The quaternion of a matrix with an entry that is not finite: the first such entry.
    for (int c = 0; c < 9; ++c) {
      double v = 0;
      const int field = kKittiRotationFields[c];
      if (field < static_cast<int>(fields.size()) &&
          !(ParseNumber(fields[field], v) && std::isfinite(v))) {
        column = field;
        name = kKittiNames[field];
        break;
      }
    }
  }
  const std::string text =
      column >= 0 && column < static_cast<int>(fields.size()) ? std::string(fields[column]) : "";
  return LineError(static_cast<int>(line) + 1,
                   absl::StrCat("column ", name, ": '", text,
                                NoValue(text) ? "' is no value" : "' is not finite",
                                bad == 7 ? "" : kAsMissingHint));
}

}  // namespace

absl::StatusOr<int64_t> TakeInvalidFrames(TrajectoryFile& f, bool as_missing,
                                          const PoseRule& rule) {
  const size_t frames = f.time.size();
  int64_t missing = 0;
  for (size_t line = 0, k = 0; line < f.lines.size() && k < frames; ++line) {
    if (!f.lines[line].data) continue;
    const size_t frame = k++;
    if (!f.weight.empty() && f.weight[frame] == 0) continue;
    // The first value of the frame that is not finite: its index among x, y, z, qw, .. qz.
    int bad = std::isfinite(f.time[frame]) ? -1 : 7;
    for (int c = 0; c < 3 && bad < 0 && !f.position.empty(); ++c) {
      if (!std::isfinite(f.position[3 * frame + c])) bad = c;
    }
    for (int c = 0; c < 4 && bad < 0 && !f.orientation.empty(); ++c) {
      if (!std::isfinite(f.orientation[4 * frame + c])) bad = 3 + c;
    }
    absl::Status refused;
    if (bad < 0 && rule) {
      refused = rule(frame, f.position.empty() ? nullptr : &f.position[3 * frame],
                     f.orientation.empty() ? nullptr : &f.orientation[4 * frame]);
    }
    if (bad < 0 && refused.ok()) continue;
    if (as_missing && bad < 7) {
      if (f.weight.empty()) f.weight.assign(frames, 1.0);
      f.weight[frame] = 0;
      ++missing;
      continue;
    }
    if (bad < 0) {
      return LineError(static_cast<int>(line) + 1,
                       absl::StrCat(refused.message(), kAsMissingHint));
    }
    return NotFiniteError(f, line, bad);
  }
  return missing;
}

namespace {

// The columns a data line's frame replaces, with the frame's values, in column order.
struct Replaced {
  int column[12];
  double value[12];
  int count = 0;
  void Add(int c, double v) { column[count] = c, value[count] = v, ++count; }
};

Replaced ReplacedOf(const TrajectoryFile& f, absl::Span<const double> position,
                    absl::Span<const double> orientation, size_t frame) {
  Replaced r;
  if (f.format == FileFormat::kKitti) {
    if (!position.empty()) {
      for (int c = 0; c < 3; ++c) r.Add(kKittiTranslationFields[c], position[3 * frame + c]);
    }
    if (!orientation.empty()) {
      double m[9];
      RotationMatrixFromQuaternion(&orientation[4 * frame], m);
      for (int c = 0; c < 9; ++c) r.Add(kKittiRotationFields[c], m[c]);
    }
    return r;
  }
  if (f.position_columns[0] >= 0 && !position.empty()) {
    for (int c = 0; c < 3; ++c) r.Add(f.position_columns[c], position[3 * frame + c]);
  }
  if (f.orientation_columns[0] >= 0 && !orientation.empty()) {
    for (int c = 0; c < 4; ++c) r.Add(f.orientation_columns[c], orientation[4 * frame + c]);
  }
  return r;
}

// The longest text of a value in to_chars' shortest form ("-2.2250738585072014e-308").
constexpr size_t kShortestChars = 24;

// Bytes that FormatLines may write for lines [begin, end) when `replaced` values a data line are
// printed anew: the lines' text (the byte-order mark before line 0 among it), a CR LF each, and
// the longest text for every replaced value.
size_t FormatBound(const TrajectoryFile& f, size_t begin, size_t end, int replaced) {
  const size_t lines = end - begin;
  return f.LineEnd(end - 1) - (begin == 0 ? 0 : f.lines[begin].begin) + 2 * lines +
         lines * static_cast<size_t>(replaced) * kShortestChars;
}

// Lines [begin, end) of `f`, the first data line among them frame `frame`, written from `out`
// on (FormatBound bytes at most); the end of what was written.
char* FormatLines(const TrajectoryFile& f, absl::Span<const double> position,
                  absl::Span<const double> orientation, size_t begin, size_t end, size_t frame,
                  char* out) {
  const char separator = Whitespace(f.format) ? ' ' : ',';
  const auto copy = [&out](absl::string_view text) {
    std::memcpy(out, text.data(), text.size());
    out += text.size();
  };
  std::vector<absl::string_view> fields;
  if (begin == 0 && !f.lines.empty()) copy(f.text.view().substr(0, f.lines[0].begin));
  for (size_t i = begin; i < end; ++i) {
    absl::string_view text = f.LineText(i);
    if (!f.lines[i].data) {
      copy(text);
      *out++ = '\n';
      continue;
    }
    // A line ending in CR LF (a file from Windows) keeps it.
    const bool crlf = absl::ConsumeSuffix(&text, "\r");
    SplitFields(text, f.format, fields);
    const Replaced r = ReplacedOf(f, position, orientation, frame++);
    for (size_t c = 0; c < fields.size(); ++c) {
      if (c > 0) *out++ = separator;
      int k = 0;
      while (k < r.count && r.column[k] != static_cast<int>(c)) ++k;
      if (k < r.count) {
        out = std::to_chars(out, out + kShortestChars, r.value[k]).ptr;
      } else {
        copy(fields[c]);
      }
    }
    if (crlf) *out++ = '\r';
    *out++ = '\n';
  }
  return out;
}

// The frame of each block's first data line, blocks of `block_lines` lines.
std::vector<size_t> FirstFrames(const TrajectoryFile& f, size_t block_lines) {
  const size_t n = f.lines.size();
  std::vector<size_t> first((n + block_lines - 1) / block_lines, 0);
  for (size_t k = 0, frames = 0; k < first.size(); ++k) {
    first[k] = frames;
    for (size_t i = k * block_lines; i < std::min(n, (k + 1) * block_lines); ++i) {
      frames += f.lines[i].data;
    }
  }
  return first;
}

// A block's text: allocated to FormatBound and left uninitialised, so only the bytes written
// are faulted in. WriteTrajectory reuses the buffers the sink is done with, so they are faulted
// in once (freed, a long file's blocks went back to the system one by one and came back
// zeroed).
struct FormattedBlock {
  std::unique_ptr<char[]> bytes;
  size_t capacity = 0, size = 0;
};

}  // namespace

absl::Status WriteTrajectory(const TrajectoryFile& f, absl::Span<const double> position,
                             absl::Span<const double> orientation,
                             const std::function<absl::Status(absl::string_view)>& sink) {
  // Blocks of lines, formatted by one thread a core at most kAhead blocks ahead of the sink.
  constexpr size_t kBlockLines = 32768, kAhead = 4;
  const size_t n = f.lines.size();
  const std::vector<size_t> first_frame = FirstFrames(f, kBlockLines);
  const size_t blocks = first_frame.size();
  const int replaced = ReplacedOf(f, position, orientation, 0).count;
  std::vector<FormattedBlock> text(blocks), spare;
  std::vector<char> done(blocks, 0);
  std::mutex mu;
  std::condition_variable changed;
  size_t next = 0, written = 0;
  bool stop = false;
  auto format = [&] {
    std::unique_lock<std::mutex> lock(mu);
    while (!stop && next < blocks) {
      const size_t k = next++;
      changed.wait(lock, [&] { return stop || k < written + kAhead; });
      if (stop) break;
      FormattedBlock out;
      if (!spare.empty()) out = std::move(spare.back()), spare.pop_back();
      lock.unlock();
      const size_t begin = k * kBlockLines, end = std::min(n, begin + kBlockLines);
      if (const size_t bound = FormatBound(f, begin, end, replaced); out.capacity < bound) {
        out.bytes.reset(new char[bound]);
        out.capacity = bound;
      }
      out.size = static_cast<size_t>(
          FormatLines(f, position, orientation, begin, end, first_frame[k], out.bytes.get()) -
          out.bytes.get());
      if (f.separator != ',') {
        ExchangeBytes(Exchange(f.decimal_mark, true), out.bytes.get(), out.bytes.get() + out.size);
      }
      lock.lock();
      text[k] = std::move(out);
      done[k] = 1;
      changed.notify_all();
    }
  };
  std::vector<std::thread> workers;
  const size_t cores = std::max(1u, std::thread::hardware_concurrency());
  for (size_t w = 0; w < std::min(cores, blocks); ++w) workers.emplace_back(format);
  absl::Status status;
  for (size_t k = 0; k < blocks && status.ok(); ++k) {
    FormattedBlock block;
    {
      std::unique_lock<std::mutex> lock(mu);
      changed.wait(lock, [&] { return done[k] != 0; });
      block = std::move(text[k]);
    }
    status = sink(absl::string_view(block.bytes.get(), block.size));
    std::lock_guard<std::mutex> lock(mu);
    spare.push_back(std::move(block));
    written = k + 1;
    stop = !status.ok();
    changed.notify_all();
  }
  for (std::thread& t : workers) t.join();
  return status;
}

std::string FormatTrajectory(const TrajectoryFile& f, absl::Span<const double> position,
                             absl::Span<const double> orientation) {
  std::string out;
  (void)WriteTrajectory(f, position, orientation, [&](absl::string_view block) {
    out.append(block.data(), block.size());
    return absl::OkStatus();
  });
  return out;
}

}  // namespace posefair
