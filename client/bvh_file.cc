// BVH reading as a line scanner over the header (joints nest by braces) and a number scanner
// over the frame lines; writing walks each frame line's tokens so separators stay as read.
#include "client/bvh_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/file_io.h"
#include "client/parallel_for.h"

namespace posefair {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// The file's lines as [begin, end) offsets without their line endings (nor a byte-order mark
// before the first: the header bytes, it among them, are written back as read).
struct Lines {
  explicit Lines(const std::string& text) {
    size_t begin = ByteOrderMarkSize(text);
    while (begin < text.size()) {
      size_t end = text.find('\n', begin);
      const size_t next = end == std::string::npos ? text.size() : end + 1;
      if (end == std::string::npos) end = text.size();
      size_t stop = end;
      if (stop > begin && text[stop - 1] == '\r') --stop;
      spans.emplace_back(begin, stop);
      begin = next;
    }
  }
  std::vector<std::pair<size_t, size_t>> spans;
};

absl::Status LineError(int line, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("line ", line, ": ", what));
}

// Parses one number token; false if it is not one (or not finite: `finite` says which).
bool ParseNumber(absl::string_view token, double& value, bool& finite) {
  const char* begin = token.data();
  if (!token.empty() && token[0] == '+') ++begin;
  const auto [end, error] = std::from_chars(begin, token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) {
    finite = true;
    return false;
  }
  finite = std::isfinite(value);
  return finite;
}

// The header's state while joints nest.
class HeaderReader {
 public:
  explicit HeaderReader(BvhFile& file) : file_(file) {}

  // One header line (1-based number `n`); `done` once MOTION is reached.
  absl::Status Take(absl::string_view line, int n, bool& done) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) return absl::OkStatus();
    if (!seen_hierarchy_) {
      if (line != "HIERARCHY") return LineError(n, "a BVH file starts with HIERARCHY");
      seen_hierarchy_ = true;
      return absl::OkStatus();
    }
    const size_t space = line.find_first_of(" \t");
    const absl::string_view word = line.substr(0, space);
    absl::string_view rest =
        space == absl::string_view::npos ? "" : absl::StripAsciiWhitespace(line.substr(space));
    // "JOINT name {" on one line opens the joint's braces too.
    const bool opens = word != "{" && absl::EndsWith(line, "{");
    if (word == "ROOT" || word == "JOINT") return Joint(word, rest, opens, n);
    if (word == "End") return EndSite(rest, opens, n);
    if (word == "{") return Open(n);
    if (word == "}") return Close(n);
    if (word == "OFFSET") return Offset(rest, n);
    if (word == "CHANNELS") return Channels(rest, n);
    if (word == "MOTION") {
      if (!stack_.empty() || pending_ >= 0) return LineError(n, "MOTION inside a joint's braces");
      if (file_.joints.empty()) return LineError(n, "the HIERARCHY has no joints");
      done = true;
      return absl::OkStatus();
    }
    return LineError(n, absl::StrCat("unexpected '", word, "' in the HIERARCHY"));
  }

  absl::Status End(int n) const {
    return LineError(n, seen_hierarchy_ ? "no MOTION section" : "not a BVH file (no HIERARCHY)");
  }

 private:
  absl::Status Joint(absl::string_view word, absl::string_view name, bool opens, int n) {
    if (absl::EndsWith(name, "{")) name = absl::StripAsciiWhitespace(name.substr(0, name.size() - 1));
    if (name.empty()) return LineError(n, absl::StrCat(word, " without a name"));
    if (word == "ROOT" && !stack_.empty()) return LineError(n, "ROOT inside another joint");
    if (word == "JOINT" && stack_.empty()) return LineError(n, "JOINT outside a ROOT");
    if (stack_.size() > 0 && file_.joints[stack_.back()].end_site) {
      return LineError(n, "a joint inside an End Site");
    }
    return Begin(std::string(name), false, opens, n);
  }

  absl::Status EndSite(absl::string_view rest, bool opens, int n) {
    if (!absl::StartsWith(rest, "Site")) return LineError(n, "expected 'End Site'");
    if (stack_.empty()) return LineError(n, "End Site outside a joint");
    return Begin(absl::StrCat(file_.joints[stack_.back()].name, " End"), true, opens, n);
  }

  absl::Status Begin(std::string name, bool end_site, bool opens, int n) {
    if (pending_ >= 0) return LineError(n, "expected '{' after the joint's name");
    BvhJoint j;
    j.name = std::move(name);
    j.end_site = end_site;
    j.parent = stack_.empty() ? -1 : stack_.back();
    j.header_line = n;
    file_.joints.push_back(std::move(j));
    pending_ = static_cast<int>(file_.joints.size()) - 1;
    return opens ? Open(n) : absl::OkStatus();
  }

  absl::Status Open(int n) {
    if (pending_ < 0) return LineError(n, "'{' without a joint");
    stack_.push_back(pending_);
    pending_ = -1;
    return absl::OkStatus();
  }

  absl::Status Close(int n) {
    if (stack_.empty()) return LineError(n, "'}' without an open joint");
    stack_.pop_back();
    return absl::OkStatus();
  }

  absl::Status Offset(absl::string_view rest, int n) {
    if (stack_.empty()) return LineError(n, "OFFSET outside a joint");
    BvhJoint& j = file_.joints[stack_.back()];
    std::vector<absl::string_view> v = absl::StrSplit(rest, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    bool finite;
    if (v.size() != 3 || !ParseNumber(v[0], j.offset[0], finite) ||
        !ParseNumber(v[1], j.offset[1], finite) || !ParseNumber(v[2], j.offset[2], finite)) {
      return LineError(n, absl::StrCat("joint \"", j.name, "\": OFFSET needs three numbers"));
    }
    return absl::OkStatus();
  }

  absl::Status Channels(absl::string_view rest, int n) {
    if (stack_.empty()) return LineError(n, "CHANNELS outside a joint");
    BvhJoint& j = file_.joints[stack_.back()];
    const std::string where = absl::StrCat("joint \"", j.name, "\": ");
    if (j.end_site) return LineError(n, absl::StrCat(where, "an End Site has no channels"));
    if (!j.channel_names.empty()) return LineError(n, absl::StrCat(where, "CHANNELS twice"));
    std::vector<absl::string_view> v = absl::StrSplit(rest, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    int count = 0;
    if (v.empty() || !absl::SimpleAtoi(v[0], &count) || count < 0 ||
        count != static_cast<int>(v.size()) - 1) {
      return LineError(n, absl::StrCat(where, "CHANNELS must give its count and then that many names"));
    }
    int rotations = 0;
    for (int c = 0; c < count; ++c) {
      const absl::string_view name = v[c + 1];
      const std::string lower = absl::AsciiStrToLower(name);
      const int axis = lower.size() > 1 ? lower[0] - 'x' : -1;
      const absl::string_view kind = lower.size() > 1 ? absl::string_view(lower).substr(1) : "";
      const int index = file_.channels + c;
      if (axis < 0 || axis > 2 || (kind != "position" && kind != "rotation")) {
        return LineError(n, absl::StrCat(where, "unknown channel '", name, "'"));
      }
      if (kind == "position") {
        if (j.position_channel[axis] >= 0) return LineError(n, absl::StrCat(where, "'", name, "' twice"));
        j.position_channel[axis] = index;
      } else {
        for (int r = 0; r < rotations; ++r) {
          if (j.rotation_order[r] == axis) return LineError(n, absl::StrCat(where, "'", name, "' twice"));
        }
        j.rotation_order[rotations] = axis;
        j.rotation_channel[rotations++] = index;
      }
      j.channel_names.emplace_back(name);
    }
    const int positions = (j.position_channel[0] >= 0) + (j.position_channel[1] >= 0) +
                          (j.position_channel[2] >= 0);
    if ((positions != 0 && positions != 3) || (rotations != 0 && rotations != 3)) {
      return LineError(n, absl::StrCat(where, "posefair reads joints with all three position "
                                              "channels or none, and all three rotations or none"));
    }
    file_.channels += count;
    return absl::OkStatus();
  }

  BvhFile& file_;
  bool seen_hierarchy_ = false;
  std::vector<int> stack_;
  int pending_ = -1;  // a joint named, its '{' not yet seen
};

// "Frames: N" and "Frame Time: T" after MOTION.
absl::Status MotionCounts(const std::string& text, const Lines& lines, size_t& i, BvhFile& file) {
  auto next = [&]() -> absl::string_view {
    while (i < lines.spans.size()) {
      const auto [b, e] = lines.spans[i++];
      absl::string_view l = absl::StripAsciiWhitespace(absl::string_view(text).substr(b, e - b));
      if (!l.empty()) return l;
    }
    return "";
  };
  absl::string_view l = next();
  int64_t frames = 0;
  if (!absl::ConsumePrefix(&l, "Frames:") ||
      !absl::SimpleAtoi(absl::StripAsciiWhitespace(l), &frames) || frames < 0) {
    return LineError(static_cast<int>(i), "expected 'Frames: N' after MOTION");
  }
  l = next();
  double frame_time = 0;
  bool finite;
  if (!absl::ConsumePrefix(&l, "Frame Time:") ||
      !ParseNumber(absl::StripAsciiWhitespace(l), frame_time, finite) || !(frame_time > 0)) {
    return LineError(static_cast<int>(i), "expected 'Frame Time: SECONDS' (> 0) after Frames");
  }
  file.frames = frames;
  file.frame_time = frame_time;
  return absl::OkStatus();
}

// The joint and channel a value index belongs to, for messages.
std::string ChannelOf(const BvhFile& file, int index) {
  int first = 0;
  for (const BvhJoint& j : file.joints) {
    const int n = static_cast<int>(j.channel_names.size());
    if (index < first + n) {
      return absl::StrCat("joint \"", j.name, "\" channel ", j.channel_names[index - first]);
    }
    first += n;
  }
  return "no channel";
}

absl::Status FrameValues(const BvhFile& file, absl::string_view line, int n, int64_t frame,
                         double* out) {
  int count = 0;
  size_t p = 0;
  while (true) {
    while (p < line.size() && IsSpace(line[p])) ++p;
    if (p == line.size()) break;
    size_t e = p;
    while (e < line.size() && !IsSpace(line[e])) ++e;
    const absl::string_view token = line.substr(p, e - p);
    if (count >= file.channels) {
      return LineError(n, absl::StrCat("frame ", frame, ": more than the header's ",
                                       file.channels, " values"));
    }
    bool finite;
    if (!ParseNumber(token, out[count], finite)) {
      return LineError(n, absl::StrCat("frame ", frame, ", ", ChannelOf(file, count), ": '",
                                       token, finite ? "' is not a number" : "' is not finite"));
    }
    ++count;
    p = e;
  }
  if (count != file.channels) {
    return LineError(n, absl::StrCat("frame ", frame, ": ", count, " values, the header's channels need ",
                                     file.channels, " (", ChannelOf(file, count), " has none)"));
  }
  return absl::OkStatus();
}

// Appends `v` to 1e-10, without trailing zeros ("-0" as "0"): below 1e8 as an integer count
// of 1e-10 (exact to half a step; millions of values a file, so no general formatter), beyond
// by std::to_chars, fixed to 1e15 and shortest from there, where fixed notation has no digits
// to spare.
void AppendNumber(double v, std::string& out) {
  constexpr uint64_t kSteps = 10'000'000'000;  // 1e-10 steps per unit
  char buffer[64];
  if (!(std::abs(v) < 1e8)) {
    const auto r = std::abs(v) < 1e15
                       ? std::to_chars(buffer, buffer + sizeof(buffer), v, std::chars_format::fixed, 10)
                       : std::to_chars(buffer, buffer + sizeof(buffer), v);
    char* end = r.ptr;
    if (std::abs(v) < 1e15) {
      while (end[-1] == '0') --end;
      if (end[-1] == '.') --end;
    }
    out.append(buffer, end);
    return;
  }
  const uint64_t scaled = static_cast<uint64_t>(std::llround(std::abs(v) * 1e10));
  if (scaled == 0) {
    out.push_back('0');
    return;
  }
  if (v < 0) out.push_back('-');
  char* end = std::to_chars(buffer, buffer + sizeof(buffer), scaled / kSteps).ptr;
  uint64_t fraction = scaled % kSteps;
  if (fraction != 0) {
    *end++ = '.';
    int digits = 10;
    while (fraction % 10 == 0) fraction /= 10, --digits;
    for (int i = digits - 1; i >= 0; --i) end[i] = static_cast<char>('0' + fraction % 10), fraction /= 10;
    end += digits;
  }
  out.append(buffer, end);
}

}  // namespace

absl::StatusOr<BvhFile> ParseBvh(std::string text) {
  BvhFile file;
  file.text = std::move(text);
  const std::string& t = file.text;
  const Lines lines(t);
  HeaderReader header(file);
  size_t i = 0;
  for (bool done = false; !done; ++i) {
    if (i == lines.spans.size()) return header.End(static_cast<int>(i));
    const auto [b, e] = lines.spans[i];
    const absl::string_view line = absl::string_view(t).substr(b, e - b);
    if (absl::Status s = header.Take(line, static_cast<int>(i + 1), done); !s.ok()) return s;
  }
  if (absl::Status s = MotionCounts(t, lines, i, file); !s.ok()) return s;
  file.first_frame_line = static_cast<int>(i + 1);
  file.motion_begin = i < lines.spans.size() ? lines.spans[i].first : t.size();
  size_t last = lines.spans.size();  // blank lines at the end are not frames
  while (last > i && absl::StripAsciiWhitespace(absl::string_view(t).substr(
                         lines.spans[last - 1].first,
                         lines.spans[last - 1].second - lines.spans[last - 1].first)).empty()) {
    --last;
  }
  const int64_t found = static_cast<int64_t>(last - i);
  if (found != file.frames) {
    return LineError(file.first_frame_line,
                     absl::StrCat("'Frames: ", file.frames, "' but the file has ", found,
                                  " frame lines"));
  }
  file.values.resize(static_cast<size_t>(file.frames) * file.channels);
  for (int64_t f = 0; f < file.frames; ++f) file.frame_lines.push_back(lines.spans[i + f]);
  // The frame lines parse on every core; the first bad line in file order is the error.
  std::vector<absl::Status> bad(ParallelParts(file.frames));
  ParallelForParts(file.frames, [&](int64_t part, int64_t begin, int64_t end) {
    for (int64_t f = begin; f < end && bad[part].ok(); ++f) {
      const auto [b, e] = file.frame_lines[f];
      bad[part] = FrameValues(file, absl::string_view(t).substr(b, e - b),
                              static_cast<int>(i + f + 1), f, &file.values[f * file.channels]);
    }
  });
  for (const absl::Status& s : bad) {
    if (!s.ok()) return s;
  }
  return file;
}

absl::StatusOr<BvhFile> ReadBvhFile(const std::string& path) {
  absl::StatusOr<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ParseBvh(*std::move(text));
}

namespace {

// Frame lines [begin, end) with the bytes before each (line endings, blank lines) as read.
void FormatFrames(const BvhFile& file, absl::Span<const double> values,
                  absl::Span<const uint8_t> replace, absl::Span<const uint8_t> keep_line,
                  int64_t begin, int64_t end, std::string& out) {
  const std::string& t = file.text;
  size_t copied = begin == 0 ? file.motion_begin : file.frame_lines[begin - 1].second;
  for (int64_t f = begin; f < end; ++f) {
    const auto [b, e] = file.frame_lines[f];
    out.append(t, copied, b - copied);
    copied = e;
    if (!keep_line.empty() && keep_line[f]) {
      out.append(t, b, e - b);
      continue;
    }
    int c = 0;
    size_t p = b;
    while (p < e) {
      size_t s = p;
      while (s < e && IsSpace(t[s])) ++s;
      out.append(t, p, s - p);
      if (s == e) break;
      size_t token_end = s;
      while (token_end < e && !IsSpace(t[token_end])) ++token_end;
      const size_t v = f * file.channels + c;
      if (replace[c] && values[v] != file.values[v]) {  // an unchanged value keeps its text
        AppendNumber(values[v], out);
      } else {
        out.append(t, s, token_end - s);
      }
      ++c;
      p = token_end;
    }
  }
}

}  // namespace

std::vector<std::string> FormatBvhPieces(const BvhFile& file, absl::Span<const double> values,
                                         absl::Span<const uint8_t> replace,
                                         absl::Span<const uint8_t> keep_line) {
  const std::string& t = file.text;
  // Piece 0 is the header, then one piece per part's frames, in order; the last also holds
  // what follows the last frame line.
  std::vector<std::string> pieces(ParallelParts(file.frames) + 1);
  pieces[0] = t.substr(0, file.motion_begin);
  ParallelForParts(file.frames, [&](int64_t part, int64_t begin, int64_t end) {
    std::string& piece = pieces[part + 1];
    piece.reserve(static_cast<size_t>((end - begin) * 1.5 * t.size() /
                                      std::max<int64_t>(file.frames, 1)));
    FormatFrames(file, values, replace, keep_line, begin, end, piece);
  });
  const size_t copied =
      file.frames > 0 ? file.frame_lines[file.frames - 1].second : file.motion_begin;
  pieces.back().append(t, copied, std::string::npos);
  return pieces;
}

std::string FormatBvh(const BvhFile& file, absl::Span<const double> values,
                      absl::Span<const uint8_t> replace, absl::Span<const uint8_t> keep_line) {
  std::string out;
  for (const std::string& piece : FormatBvhPieces(file, values, replace, keep_line)) out += piece;
  return out;
}

}  // namespace posefair
