// libFuzzer target: bytes as StreamRequests (the first with the config), through a
// StreamSession: per-frame validation, the live smoothers, the flush and the responses.
#include <cstddef>
#include <cstdint>

#include "posefair/v1/posefair.pb.h"
#include "server/stream_session.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posefair::v1::StreamRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  posefair::StreamLimits limits;
  limits.max_tracks = 8;
  limits.max_pending_frames = 512;  // the server's flag bounds the window the same way
  limits.max_iterations = 30;
  absl::StatusOr<std::unique_ptr<posefair::StreamSession>> session =
      posefair::StreamSession::Create(request.config(), limits, [] { return false; });
  if (!session.ok()) return 0;
  // The same message twice: the second continues each track (or breaks its time order).
  for (int pass = 0; pass < 2; ++pass) {
    if (!(*session)->Take(request).ok()) return 0;
  }
  if (!(*session)->Finish().ok()) return 0;
  posefair::v1::StreamResponse response;
  while ((*session)->NextResponse(1000, &response)) response.Clear();
  return 0;
}
