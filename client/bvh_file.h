// BVH (Biovision hierarchy) skeleton animation files: the header's joints and channels, the
// frames' values, and the file written back with chosen channels replaced and every other
// byte as read.
#ifndef POSEFAIR_CLIENT_BVH_FILE_H_
#define POSEFAIR_CLIENT_BVH_FILE_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "client/euler_angles.h"

namespace posefair {

struct BvhJoint {
  std::string name;  // as the header writes it (any printable characters); "End Site" ones
                     // are named after their parent: "<parent> End"
  int parent = -1;   // index into BvhFile::joints; -1 for a ROOT
  std::array<double, 3> offset = {0, 0, 0};  // from the parent, in file units
  bool end_site = false;
  int header_line = 0;  // 1-based line of its ROOT / JOINT / End Site keyword
  // Value indices on a frame line of this joint's channels, or -1: X, Y, Z position, and the
  // three rotations in the header's order (degrees).
  std::array<int, 3> position_channel = {-1, -1, -1};
  std::array<int, 3> rotation_channel = {-1, -1, -1};
  EulerOrder rotation_order = {2, 1, 0};
  std::vector<std::string> channel_names;  // as listed, for error messages

  bool has_position() const { return position_channel[0] >= 0; }
  bool has_rotation() const { return rotation_channel[0] >= 0; }
};

// Class invariant: values.size() == frames * channels and frame_lines.size() == frames.
struct BvhFile {
  std::string text;           // the file as read
  size_t motion_begin = 0;    // offset of the first frame line; the bytes before are kept
  std::vector<BvhJoint> joints;  // in header order, parents before children
  int64_t frames = 0;
  double frame_time = 0;      // seconds
  int channels = 0;           // values per frame line
  std::vector<double> values;  // frames x channels, in file units and degrees
  std::vector<std::pair<size_t, size_t>> frame_lines;  // [begin, end) in text, no line ending
  int first_frame_line = 0;   // 1-based line number of frame 0
};

// Reads a BVH file's text. InvalidArgument naming the line (and the joint and channel where
// one is meant) for: no HIERARCHY or MOTION, a malformed joint or channel list, a channel
// count a frame line does not match, a value that is not a finite number, or a `Frames:`
// count the lines disagree with.
absl::StatusOr<BvhFile> ParseBvh(std::string text);
absl::StatusOr<BvhFile> ReadBvhFile(const std::string& path);

// The file with each channel c where `replace[c]` taken from `values` (frames x channels) on
// every frame line whose `keep_line` is 0 (empty: none kept); other values, and values equal
// to what the file holds, keep their text,
// separators and line endings stay, and the header is copied byte for byte. New values are
// printed to 1e-10 (degrees or file units), trailing zeros dropped.
std::string FormatBvh(const BvhFile& file, absl::Span<const double> values,
                      absl::Span<const uint8_t> replace, absl::Span<const uint8_t> keep_line);

// The same text as consecutive pieces (formatted on every core), for writing without joining
// them first: a 10-minute take's text is 50-100 MB.
std::vector<std::string> FormatBvhPieces(const BvhFile& file, absl::Span<const double> values,
                                         absl::Span<const uint8_t> replace,
                                         absl::Span<const uint8_t> keep_line);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_BVH_FILE_H_
