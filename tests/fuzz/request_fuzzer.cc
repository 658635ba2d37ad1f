// libFuzzer target: bytes as a SmoothRequest, through the codec's views, validation and the
// solvers, as the service takes them. Whatever the bytes, no crash, hang or sanitizer report.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "core/batch/smoother.h"
#include "posefair/v1/posefair.pb.h"
#include "server/track_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posefair::v1::SmoothRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  absl::StatusOr<posefair::SmoothingOptions> parsed = posefair::FromProto(request.options());
  if (!parsed.ok()) return 0;
  posefair::SmoothingOptions options = *std::move(parsed);
  // Bound the work per input as the server's --max_iterations and frame limits do.
  if (options.max_iterations == 0 || options.max_iterations > 30) {
    options.max_iterations = std::min(std::max(options.max_iterations, 0), 30);
    if (options.max_iterations == 0) options.max_iterations = 30;
  }
  for (const posefair::v1::Track& track : request.tracks()) {
    if (track.time_size() > 4096) continue;
    posefair::v1::Track out;
    const posefair::TrackOutput o = posefair::PrepareOutput(track, out);
    (void)posefair::SmoothTrack(posefair::ViewOf(track), options, o);
  }
  return 0;
}
