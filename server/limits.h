// The service's limits: the one place their defaults are written (the flags of posefair-server
// take theirs from here) and the view a live stream gets of them.
#ifndef POSEFAIR_SERVER_LIMITS_H_
#define POSEFAIR_SERVER_LIMITS_H_

#include <cstdint>

#include "core/live/fixed_lag_smoother.h"

namespace posefair {

struct ServiceLimits {
  // Largest message a call may send or receive (bytes). A larger Smooth request gets a
  // RESOURCE_EXHAUSTED that names SmoothChunked; the transport refuses anything past 4x this
  // before it is parsed.
  int64_t max_message_bytes = 4 << 20;
  // Frames in one request, summed over its tracks; beyond: RESOURCE_EXHAUSTED.
  int64_t max_frames_per_request = 10'000'000;
  // Tracks in one request or chunked call; beyond: RESOURCE_EXHAUSTED.
  int max_tracks_per_request = 1000;
  // Frames in one SmoothChunked call, summed over its tracks (the server holds them all).
  int64_t max_frames_per_chunked_call = 50'000'000;
  // Frames in one track of a Smooth or SmoothChunked call.
  int64_t max_frames_per_track = 5'000'000;
  // Largest SmoothingOptions.max_iterations a call may ask for (0 asks for the default).
  int max_iterations = 100'000;
  // SmoothStream calls open at once; beyond: RESOURCE_EXHAUSTED.
  int max_streams = 256;
  // Frames a live track may hold unsent (its fixed-lag window); past it the oldest come back
  // early. Bounds a stream's memory and its work per frame whatever lag it asks for.
  int max_stream_pending_frames = kDefaultMaxPendingFrames;
  // Batch calls (Smooth, SmoothChunked) in flight at once, and from one peer address; beyond:
  // RESOURCE_EXHAUSTED naming the limit. 0: no limit.
  int max_concurrent_calls = 64;
  int max_calls_per_peer = 32;
  // Threads that run the batch calls' solves (each also uses the worker pool). 0: one per core.
  int call_threads = 0;
  // Seconds a SmoothStream or SmoothChunked call may wait for its client's next message; then
  // it ends with DEADLINE_EXCEEDED (a stream's frames are flushed back first). 0: no limit.
  double stream_idle_timeout_seconds = 120;
};

// What a SmoothStream call is held to: the stream's share of ServiceLimits (a default
// StreamLimits is that of a default ServiceLimits).
struct StreamLimits {
  int max_tracks = ServiceLimits().max_tracks_per_request;  // tracks in one stream
  // Per track; the fixed-lag window emits early beyond it.
  int max_pending_frames = ServiceLimits().max_stream_pending_frames;
  int max_iterations = ServiceLimits().max_iterations;  // the largest options.max_iterations
  // A stream whose client sends nothing for this long is flushed and ended with
  // DEADLINE_EXCEEDED, so an abandoned connection cannot hold a stream slot forever. 0: never.
  double idle_timeout_seconds = ServiceLimits().stream_idle_timeout_seconds;
};

inline StreamLimits StreamLimitsOf(const ServiceLimits& limits) {
  StreamLimits s;
  s.max_tracks = limits.max_tracks_per_request;
  s.max_pending_frames = limits.max_stream_pending_frames;
  s.max_iterations = limits.max_iterations;
  s.idle_timeout_seconds = limits.stream_idle_timeout_seconds;
  return s;
}

}  // namespace posefair

#endif  // POSEFAIR_SERVER_LIMITS_H_
