// libFuzzer target: bytes as a BVH file through the parser and, when it parses, the skeleton
// tracks, the continuous Euler write-back and the writer, whose output must parse again with
// the same frames and channels.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "client/bvh_file.h"
#include "client/bvh_skeleton.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  absl::StatusOr<posefair::BvhFile> file =
      posefair::ParseBvh(std::string(reinterpret_cast<const char*>(data), size));
  if (!file.ok()) return 0;
  const posefair::SkeletonAnimation a = posefair::BvhAnimation(*file);
  std::vector<uint8_t> replace;
  const std::vector<double> values = posefair::BvhValues(*file, a.tracks, {}, replace);
  absl::StatusOr<posefair::BvhFile> back =
      posefair::ParseBvh(posefair::FormatBvh(*file, values, replace, {}));
  if (!back.ok() || back->frames != file->frames || back->channels != file->channels) std::abort();
  return 0;
}
