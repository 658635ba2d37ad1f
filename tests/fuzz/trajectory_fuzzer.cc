// libFuzzer target: bytes as a tracker file in each format and detected, through the parser
// and, when it parses, the writer (the CLI's file reading and writing back).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "client/trajectory_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  for (std::optional<posefair::FileFormat> format :
       {std::optional<posefair::FileFormat>(), std::optional(posefair::FileFormat::kTum),
        std::optional(posefair::FileFormat::kEuroc), std::optional(posefair::FileFormat::kCsv)}) {
    absl::StatusOr<posefair::TrajectoryFile> file = posefair::ParseTrajectory(std::string(text), format);
    if (!file.ok()) continue;
    (void)posefair::FormatTrajectory(*file, file->position, file->orientation);
  }
  return 0;
}
