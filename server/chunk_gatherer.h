// SmoothChunked's chunks gathered into whole tracks, and the whole tracks cut back into reply
// chunks: the chunking rules of the wire contract, apart from the call that carries them.
#ifndef POSEFAIR_SERVER_CHUNK_GATHERER_H_
#define POSEFAIR_SERVER_CHUNK_GATHERER_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "grpcpp/grpcpp.h"
#include "posefair/v1/posefair.pb.h"
#include "server/limits.h"

namespace posefair {

// Gathers a SmoothChunked call's chunks into whole tracks. Runs of consecutive frames arrive
// per track; a track's chunks are consecutive and its name identifies it. They are gathered
// whole: the objective couples every frame. Class invariant: tracks() holds every frame taken,
// within the limits, and every track's columns are those of its first chunk.
class ChunkGatherer {
 public:
  explicit ChunkGatherer(const ServiceLimits& limits) : limits_(limits) {}

  // Takes chunk `index` (from 0); an error names the chunk, the track and the limit.
  // `new_track` says whether it started a track. A first chunk with options only (no frames,
  // no name) starts no track.
  grpc::Status Take(const v1::SmoothChunk& chunk, int64_t index, bool& new_track);

  const v1::SmoothingOptions& options() const { return options_; }
  const std::vector<v1::Track>& tracks() const { return tracks_; }

 private:
  grpc::Status StartTrack(const std::string& name, int64_t index);

  const ServiceLimits& limits_;
  v1::SmoothingOptions options_;
  std::vector<v1::Track> tracks_;
  std::map<std::string, size_t> seen_;
  int64_t frames_ = 0;
};

// The reply chunks of smoothed tracks, in order: each track in runs of kFramesPerChunk frames,
// its diagnostics with its last; at least one chunk per track, so an empty track gets its
// diagnostics too.
class ChunkReplies {
 public:
  ChunkReplies(const std::vector<v1::Track>* tracks,
               const std::vector<v1::TrackDiagnostics>* diagnostics)
      : tracks_(tracks), diagnostics_(diagnostics) {}
  // The next chunk into `reply`; false when every chunk was given.
  bool Next(v1::SmoothChunk* reply);

 private:
  const std::vector<v1::Track>* tracks_;
  const std::vector<v1::TrackDiagnostics>* diagnostics_;
  size_t track_ = 0;
  int begin_ = 0;
};

// RESOURCE_EXHAUSTED for a count over its limit, and for a track over max_frames_per_track.
grpc::Status Exhausted(int64_t got, int64_t limit, const char* what, const char* flag,
                       const char* hint = "");
grpc::Status TrackTooLong(const std::string& name, size_t index, int64_t frames, int64_t limit);

}  // namespace posefair

#endif  // POSEFAIR_SERVER_CHUNK_GATHERER_H_
