// Handlers of MotionSmoother; one log line per call on stderr.
#include "server/motion_smoother_service.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/batch/smoother.h"
#include "proto/posefair/v1/chunking.h"
#include "server/call_support.h"
#include "server/smooth_stream_reactor.h"
#include "server/track_codec.h"

namespace posefair {
namespace {

grpc::Status Exhausted(int64_t got, int64_t limit, const char* what, const char* hint = "") {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      absl::StrCat(got, " ", what, " in one call; the limit is ", limit, hint));
}

grpc::Status TrackTooLong(const std::string& name, size_t index, int64_t frames, int64_t limit) {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      absl::StrCat("track \"", name, "\" (index ", index, "): ", frames,
                                   " frames or more; the limit is ", limit, " per track"));
}

template <typename T>
void AppendRange(const google::protobuf::RepeatedField<T>& from, int begin, int end,
                 google::protobuf::RepeatedField<T>* to) {
  to->Add(from.begin() + begin, from.begin() + end);
}

// Gathers a SmoothChunked call's chunks into whole tracks. Runs of consecutive frames arrive
// per track; a track's chunks are consecutive and its name identifies it. They are gathered
// whole: the objective couples every frame. Class invariant: tracks() holds every frame taken,
// within the limits, and every track's columns are those of its first chunk.
class ChunkGatherer {
 public:
  explicit ChunkGatherer(const ServiceLimits& limits) : limits_(limits) {}

  // Takes chunk `index` (from 0); an error names the chunk, the track and the limit.
  // `new_track` says whether it started a track.
  grpc::Status Take(const v1::SmoothChunk& chunk, int64_t index, bool& new_track) {
    if (index == 0) {
      options_ = chunk.options();
    } else if (chunk.has_options()) {
      return Invalid(absl::StrCat("chunk ", index, ": options belong in the first chunk only"));
    }
    const v1::Track& part = chunk.track();
    new_track = tracks_.empty() || tracks_.back().name() != part.name();
    if (new_track) {
      if (grpc::Status s = StartTrack(part.name(), index); !s.ok()) return s;
    } else if (!SameColumns(tracks_.back(), part)) {
      return Invalid(absl::StrCat("chunk ", index, ", track \"", part.name(), "\" (frame ",
                                  tracks_.back().time_size(),
                                  "): it carries other columns than the track's earlier chunks"));
    }
    v1::Track& t = tracks_.back();
    frames_ += part.time_size();
    if (t.time_size() + part.time_size() > limits_.max_frames_per_track) {
      return TrackTooLong(t.name(), tracks_.size() - 1, t.time_size() + part.time_size(),
                          limits_.max_frames_per_track);
    }
    if (frames_ > limits_.max_frames_per_chunked_call) {
      return Exhausted(frames_, limits_.max_frames_per_chunked_call, "frames");
    }
    t.mutable_time()->MergeFrom(part.time());
    t.mutable_position()->MergeFrom(part.position());
    t.mutable_orientation()->MergeFrom(part.orientation());
    t.mutable_weight()->MergeFrom(part.weight());
    return grpc::Status::OK;
  }

  const v1::SmoothingOptions& options() const { return options_; }
  const std::vector<v1::Track>& tracks() const { return tracks_; }

 private:
  static grpc::Status Invalid(std::string message) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::move(message));
  }

  // Columns present in one chunk of a track must be present in all of them.
  static bool SameColumns(const v1::Track& t, const v1::Track& part) {
    return (t.position_size() > 0) == (part.position_size() > 0) &&
           (t.orientation_size() > 0) == (part.orientation_size() > 0) &&
           (t.weight_size() > 0) == (part.weight_size() > 0);
  }

  grpc::Status StartTrack(const std::string& name, int64_t index) {
    if (!seen_.emplace(name, tracks_.size()).second) {
      return Invalid(absl::StrCat("chunk ", index, ": track \"", name,
                                  "\" continues after another track (send each track's chunks "
                                  "together)"));
    }
    if (static_cast<int>(tracks_.size()) >= limits_.max_tracks_per_request) {
      return Exhausted(tracks_.size() + 1, limits_.max_tracks_per_request, "tracks");
    }
    tracks_.emplace_back();
    tracks_.back().set_name(name);
    return grpc::Status::OK;
  }

  const ServiceLimits& limits_;
  v1::SmoothingOptions options_;
  std::vector<v1::Track> tracks_;
  std::map<std::string, size_t> seen_;
  int64_t frames_ = 0;
};

// Sends a smoothed track back in chunks of kFramesPerChunk frames, its diagnostics with the
// last; at least one chunk, so even an empty track gets its diagnostics. False when the client
// went away.
bool WriteChunks(const v1::Track& r, const v1::TrackDiagnostics& diagnostics,
                 grpc::ServerReaderWriter<v1::SmoothChunk, v1::SmoothChunk>* stream) {
  const int n = r.time_size();
  const bool has_p = r.position_size() > 0, has_q = r.orientation_size() > 0;
  int begin = 0;
  do {
    const int end = std::min(n, begin + v1::kFramesPerChunk);
    v1::SmoothChunk reply;
    v1::Track* t = reply.mutable_track();
    t->set_name(r.name());
    AppendRange(r.time(), begin, end, t->mutable_time());
    if (has_p) AppendRange(r.position(), 3 * begin, 3 * end, t->mutable_position());
    if (has_q) AppendRange(r.orientation(), 4 * begin, 4 * end, t->mutable_orientation());
    if (end == n) *reply.mutable_diagnostics() = diagnostics;
    if (!stream->Write(reply)) return false;
    begin = end;
  } while (begin < n);
  return true;
}

}  // namespace

grpc::Status MotionSmootherService::SmoothTracks(grpc::ServerContext* context,
                                                 const v1::SmoothingOptions& proto_options,
                                                 const std::vector<const v1::Track*>& in,
                                                 const std::vector<v1::Track*>& out,
                                                 std::vector<v1::TrackDiagnostics>& diagnostics) {
  if (proto_options.max_iterations() > limits_.max_iterations) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        absl::StrCat("option max_iterations ", proto_options.max_iterations(),
                                     "; the limit is ", limits_.max_iterations));
  }
  absl::StatusOr<SmoothingOptions> parsed = FromProto(proto_options);
  if (!parsed.ok()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::string(parsed.status().message()));
  }
  SmoothingOptions options = *std::move(parsed);
  const gpr_timespec deadline = context->raw_deadline();
  options.cancelled = [context, deadline] { return context->IsCancelled() || Expired(deadline); };
  const size_t n = in.size();
  std::vector<TrackOutput> outputs(n);
  for (size_t i = 0; i < n; ++i) outputs[i] = PrepareOutput(*in[i], *out[i]);
  std::vector<absl::StatusOr<TrackSummary>> results(n, absl::UnknownError("not run"));
  std::vector<std::function<void()>> jobs;
  for (size_t i = 0; i < n; ++i) {
    jobs.push_back([&, i] { results[i] = SmoothTrack(ViewOf(*in[i]), options, outputs[i]); });
  }
  pool_.RunAll(std::move(jobs));
  diagnostics.clear();
  for (size_t i = 0; i < n; ++i) {
    if (!results[i].ok()) {
      const absl::Status& s = results[i].status();
      if (s.code() == absl::StatusCode::kCancelled) {
        return Expired(deadline)
                   ? grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                                  "deadline exceeded while smoothing")
                   : grpc::Status(grpc::StatusCode::CANCELLED, "call cancelled while smoothing");
      }
      return grpc::Status(ToGrpc(s.code()), absl::StrCat("track \"", in[i]->name(), "\" (index ", i,
                                                         "): ", s.message()));
    }
    diagnostics.push_back(ToProto(in[i]->name(), *results[i]));
  }
  return grpc::Status::OK;
}

grpc::Status MotionSmootherService::Smooth(grpc::ServerContext* context,
                                           const v1::SmoothRequest* request,
                                           v1::SmoothResponse* response) {
  CallLog log("Smooth", log_calls_);
  if (grpc::Status admitted = Admit(*context); !admitted.ok()) return log.Finish(admitted);
  const InFlight in_flight(in_flight_);
  int64_t frames = 0;
  for (const v1::Track& t : request->tracks()) frames += t.time_size();
  log.Count(request->tracks_size(), frames);
  if (request->tracks_size() > limits_.max_tracks_per_request) {
    return log.Finish(Exhausted(request->tracks_size(), limits_.max_tracks_per_request, "tracks"));
  }
  if (frames > limits_.max_frames_per_request) {
    return log.Finish(Exhausted(frames, limits_.max_frames_per_request, "frames",
                                " (SmoothChunked takes long captures)"));
  }
  for (int i = 0; i < request->tracks_size(); ++i) {
    if (request->tracks(i).time_size() > limits_.max_frames_per_track) {
      return log.Finish(TrackTooLong(request->tracks(i).name(), i, request->tracks(i).time_size(),
                                     limits_.max_frames_per_track));
    }
  }
  std::vector<const v1::Track*> in;
  std::vector<v1::Track*> out;
  for (const v1::Track& t : request->tracks()) {
    in.push_back(&t);
    out.push_back(response->add_tracks());
  }
  std::vector<v1::TrackDiagnostics> diagnostics;
  const grpc::Status status = SmoothTracks(context, request->options(), in, out, diagnostics);
  if (!status.ok()) {
    response->Clear();
    return log.Finish(status);
  }
  for (v1::TrackDiagnostics& d : diagnostics) *response->add_diagnostics() = std::move(d);
  return log.Finish(status);
}

grpc::Status MotionSmootherService::SmoothChunked(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::SmoothChunk, v1::SmoothChunk>* stream) {
  CallLog log("SmoothChunked", log_calls_);
  if (grpc::Status admitted = Admit(*context); !admitted.ok()) return log.Finish(admitted);
  const InFlight in_flight(in_flight_);
  ChunkGatherer gatherer(limits_);
  v1::SmoothChunk chunk;
  for (int64_t index = 0; stream->Read(&chunk); ++index) {
    bool new_track = false;
    if (grpc::Status s = gatherer.Take(chunk, index, new_track); !s.ok()) return log.Finish(s);
    log.Count(new_track ? 1 : 0, chunk.track().time_size());
  }
  if (context->IsCancelled()) {
    return log.Finish(grpc::Status(grpc::StatusCode::CANCELLED, "call cancelled"));
  }

  const std::vector<v1::Track>& tracks = gatherer.tracks();
  std::vector<const v1::Track*> in;
  std::vector<v1::Track> results(tracks.size());
  std::vector<v1::Track*> out;
  for (size_t i = 0; i < tracks.size(); ++i) {
    in.push_back(&tracks[i]);
    out.push_back(&results[i]);
  }
  std::vector<v1::TrackDiagnostics> diagnostics;
  const grpc::Status status = SmoothTracks(context, gatherer.options(), in, out, diagnostics);
  if (!status.ok()) return log.Finish(status);
  for (size_t i = 0; i < results.size(); ++i) {
    if (!WriteChunks(results[i], diagnostics[i], stream)) {
      return log.Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    }
  }
  return log.Finish(grpc::Status::OK);
}

grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>* MotionSmootherService::SmoothStream(
    grpc::CallbackServerContext* context) {
  const StreamLimits limits = StreamLimitsOf(limits_);
  grpc::Status admitted = Admit(*context);
  // A stream holds its slot until its reactor is done; over the limit it ends at once.
  if (admitted.ok() && open_streams_.fetch_add(1) >= limits_.max_streams) {
    open_streams_.fetch_sub(1);
    admitted =
        grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                     absl::StrCat(limits_.max_streams, " live streams are open; the limit is ",
                                  limits_.max_streams));
  } else if (admitted.ok()) {
    return new SmoothStreamReactor(context, limits, in_flight_, draining_, log_calls_, admitted,
                                   &open_streams_, idle_watchdog_.get());
  }
  return new SmoothStreamReactor(context, limits, in_flight_, draining_, log_calls_, admitted,
                                 nullptr, nullptr);
}

MotionSmootherService::MotionSmootherService(WorkerPool& pool, ServiceLimits limits)
    : pool_(pool), limits_(limits) {
  if (limits_.stream_idle_timeout_seconds > 0) {
    // Four looks per limit: a silent stream ends between 1 and 1.25 limits after its last
    // message.
    const double period = std::clamp(limits_.stream_idle_timeout_seconds / 4, 0.01, 1.0);
    idle_watchdog_ = std::make_unique<IdleWatchdog>(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(period)));
  }
}

grpc::Status MotionSmootherService::Admit(const grpc::ServerContextBase& context) const {
  if (draining_) return Draining();
  if (authenticator_ != nullptr) return authenticator_->Check(context);
  return grpc::Status::OK;
}

}  // namespace posefair
