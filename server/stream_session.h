// One SmoothStream call's state: a live smoother per track, fed frames from StreamRequests and
// drained into StreamResponses (proto <-> core only; the smoothing is core's).
#ifndef POSEFAIR_SERVER_STREAM_SESSION_H_
#define POSEFAIR_SERVER_STREAM_SESSION_H_

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/live/stream_smoother.h"
#include "posefair/v1/posefair.pb.h"
#include "server/limits.h"

namespace posefair {

// What one stream may hold (the server's flags).

// A track's stats list at most this many of the frames rejected since its previous stats
// (TrackStreamStats.rejected_frame_indices; rejected_frames counts them all).
inline constexpr size_t kMaxListedRejectedFrames = 64;

class StreamSession {
 public:
  // InvalidArgument for a bad config (the option named), ResourceExhausted past the limits.
  // `cancelled` is polled by the solvers.
  static absl::StatusOr<std::unique_ptr<StreamSession>> Create(const v1::StreamConfig& config,
                                                               const StreamLimits& limits,
                                                               std::function<bool()> cancelled);

  // Pushes the request's frames, track by track; what became final is queued. InvalidArgument
  // names the track, the frame (its index in the track's stream) and the field;
  // ResourceExhausted past max_tracks.
  absl::Status Take(const v1::StreamRequest& request);
  // End of stream: every track's pending frames are queued.
  absl::Status Finish();

  // Moves up to max_frames queued frames into `response`, with the stats of the tracks
  // touched since the last response; false when there is nothing to send.
  bool NextResponse(int max_frames, v1::StreamResponse* response);

  int tracks() const { return static_cast<int>(tracks_.size()); }
  int64_t frames_in() const;

 private:
  struct TrackState {
    std::string name;
    std::unique_ptr<StreamSmoother> smoother;
    std::vector<StreamFrame> out;  // final, not yet sent
    size_t sent = 0;               // of out
    bool touched = false;          // stats owed
    std::vector<int64_t> rejected;  // frames rejected since the last stats, the first listed
  };

  StreamSession(const v1::StreamConfig& config, const StreamLimits& limits,
                std::function<bool()> cancelled)
      : config_(config), limits_(limits), cancelled_(std::move(cancelled)) {}

  absl::StatusOr<TrackState*> TrackFor(const v1::Track& frames);
  // A fixed-lag smoother lists its rejected frames in `track` (when given) for the stats.
  absl::StatusOr<std::unique_ptr<StreamSmoother>> MakeSmoother(StreamLayout layout,
                                                               TrackState* track = nullptr) const;

  v1::StreamConfig config_;
  StreamLimits limits_;
  std::function<bool()> cancelled_;
  std::vector<std::unique_ptr<TrackState>> tracks_;  // in order of first appearance
  std::map<std::string, TrackState*> by_name_;
  size_t next_track_ = 0;  // where NextResponse resumes
  bool finished_ = false;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_STREAM_SESSION_H_
