// Handlers of MotionSmoother; one log line per call on stderr.
#include "server/motion_smoother_service.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/batch/smoother.h"
#include "proto/posefair/v1/chunking.h"
#include "server/call_support.h"
#include "server/chunk_gatherer.h"
#include "server/smooth_chunked_reactor.h"
#include "server/smooth_stream_reactor.h"
#include "server/track_codec.h"

namespace posefair {

MotionSmootherService::CallStop MotionSmootherService::StopOf(grpc::ServerContextBase* context) {
  const gpr_timespec deadline = context->raw_deadline();
  return CallStop{[context, deadline] { return context->IsCancelled() || Expired(deadline); },
                  [deadline] { return Expired(deadline); }};
}

grpc::Status MotionSmootherService::SmoothInProcess(
    const v1::SmoothingOptions& options, const std::vector<const v1::Track*>& in,
    const std::vector<v1::Track*>& out, std::vector<v1::TrackDiagnostics>& diagnostics,
    std::chrono::system_clock::time_point deadline) {
  auto expired = [deadline] { return std::chrono::system_clock::now() >= deadline; };
  return SmoothTracks(CallStop{expired, expired}, options, in, out, diagnostics);
}

grpc::Status MotionSmootherService::SmoothInProcess(
    const v1::SmoothingOptions& options, const std::vector<InProcessTrack>& tracks,
    std::vector<v1::TrackDiagnostics>& diagnostics,
    std::chrono::system_clock::time_point deadline) {
  auto expired = [deadline] { return std::chrono::system_clock::now() >= deadline; };
  std::vector<TrackJob> jobs;
  for (const InProcessTrack& t : tracks) jobs.push_back(TrackJob{&t.meta, t.columns, t.out});
  return SmoothJobs(CallStop{expired, expired}, options, std::move(jobs), diagnostics);
}

grpc::Status MotionSmootherService::TrackOptions(const CallStop& stop,
                                                 const v1::SmoothingOptions& request,
                                                 const v1::Track& track, int64_t frames,
                                                 size_t index, SmoothingOptions& options,
                                                 std::vector<uint8_t>& pinned) const {
  const v1::SmoothingOptions effective = EffectiveOptions(request, track);
  const std::string where =
      track.has_options() ? absl::StrCat("track \"", track.name(), "\" (index ", index, "): ") : "";
  if (effective.max_iterations() > limits_.max_iterations) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        absl::StrCat(where, "option max_iterations ", effective.max_iterations(),
                                     "; the limit is ", limits_.max_iterations,
                                     " (--max_iterations)"));
  }
  absl::StatusOr<SmoothingOptions> parsed = FromProto(effective);
  if (!parsed.ok()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat(where, parsed.status().message()));
  }
  if (absl::Status s = PinnedFlags(track, frames, pinned); !s.ok()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat("track \"", track.name(), "\" (index ", index, "): ",
                                     s.message()));
  }
  options = *std::move(parsed);
  options.cancelled = stop.cancelled;
  // A track's two adaptive curves run on the shared pool too (it bounds the threads a call uses).
  options.run_jobs = [pool = &pool_](std::vector<std::function<void()>> jobs) {
    pool->RunAll(std::move(jobs));
  };
  return grpc::Status::OK;
}

grpc::Status MotionSmootherService::SmoothTracks(const CallStop& stop,
                                                 const v1::SmoothingOptions& options,
                                                 const std::vector<const v1::Track*>& in,
                                                 const std::vector<v1::Track*>& out,
                                                 std::vector<v1::TrackDiagnostics>& diagnostics) {
  std::vector<TrackJob> jobs;
  for (size_t i = 0; i < in.size(); ++i) {
    jobs.push_back(TrackJob{in[i], ViewOf(*in[i]), PrepareOutput(*in[i], *out[i])});
  }
  return SmoothJobs(stop, options, std::move(jobs), diagnostics);
}

grpc::Status MotionSmootherService::SmoothJobs(const CallStop& stop,
                                               const v1::SmoothingOptions& proto_options,
                                               std::vector<TrackJob> jobs,
                                               std::vector<v1::TrackDiagnostics>& diagnostics) {
  const size_t n = jobs.size();
  std::vector<SmoothingOptions> options(n);
  std::vector<std::vector<uint8_t>> pinned(n);
  for (size_t i = 0; i < n; ++i) {
    grpc::Status s = TrackOptions(stop, proto_options, *jobs[i].meta,
                                  static_cast<int64_t>(jobs[i].columns.time.size()), i, options[i],
                                  pinned[i]);
    if (!s.ok()) return s;
    jobs[i].columns.pinned = pinned[i];
  }
  std::vector<absl::StatusOr<TrackSummary>> results(n, absl::UnknownError("not run"));
  std::vector<std::function<void()>> work;
  for (size_t i = 0; i < n; ++i) {
    work.push_back([&, i] { results[i] = SmoothTrack(jobs[i].columns, options[i], jobs[i].out); });
  }
  pool_.RunAll(std::move(work));
  diagnostics.clear();
  for (size_t i = 0; i < n; ++i) {
    const std::string& name = jobs[i].meta->name();
    if (!results[i].ok()) {
      const absl::Status& s = results[i].status();
      if (s.code() == absl::StatusCode::kCancelled) {
        return stop.expired()
                   ? grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                                  "deadline exceeded while smoothing")
                   : grpc::Status(grpc::StatusCode::CANCELLED, "call cancelled while smoothing");
      }
      return grpc::Status(ToGrpc(s.code()),
                          absl::StrCat("track \"", name, "\" (index ", i, "): ", s.message()));
    }
    if (reporting_.metrics != nullptr) reporting_.metrics->TrackSmoothed(*results[i]);
    diagnostics.push_back(ToProto(name, *results[i]));
  }
  return grpc::Status::OK;
}

grpc::Status MotionSmootherService::SmoothBody(grpc::ServerContextBase* context,
                                               const v1::SmoothRequest* request,
                                               v1::SmoothResponse* response, CallLog& log) {
  if (const size_t bytes = request->ByteSizeLong();
      static_cast<int64_t>(bytes) > limits_.max_message_bytes) {
    return log.Finish(grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat("the request is ", bytes, " bytes, over the ", limits_.max_message_bytes,
                     "-byte message limit (--max_message_bytes): send captures this large with SmoothChunked (runs "
                     "of ",
                     v1::kFramesPerChunk, " frames, proto/posefair/v1/chunking.h)")));
  }
  int64_t frames = 0;
  for (const v1::Track& t : request->tracks()) frames += t.time_size();
  log.Count(request->tracks_size(), frames);
  if (request->tracks_size() > limits_.max_tracks_per_request) {
    return log.Finish(Exhausted(request->tracks_size(), limits_.max_tracks_per_request, "tracks",
                                "max_tracks_per_request"));
  }
  if (frames > limits_.max_frames_per_request) {
    return log.Finish(Exhausted(frames, limits_.max_frames_per_request, "frames",
                                "max_frames_per_request", "; SmoothChunked takes long captures"));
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
  const grpc::Status status =
      SmoothTracks(StopOf(context), request->options(), in, out, diagnostics);
  if (!status.ok()) {
    response->Clear();
    return log.Finish(status);
  }
  for (v1::TrackDiagnostics& d : diagnostics) {
    log.AddSolveSeconds(d.solve_seconds());
    *response->add_diagnostics() = std::move(d);
  }
  log.CountOut(frames);
  return log.Finish(status);
}

grpc::ServerUnaryReactor* MotionSmootherService::Smooth(grpc::CallbackServerContext* context,
                                                        const v1::SmoothRequest* request,
                                                        v1::SmoothResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  auto log = std::make_shared<CallLog>("Smooth", *context, reporting_);
  grpc::Status admitted = Admit(*context);
  const std::string peer = context->peer();
  if (admitted.ok()) admitted = budget_.Acquire(peer);
  if (!admitted.ok()) {
    reactor->Finish(log->Finish(admitted));
    return reactor;
  }
  ++in_flight_;
  calls_.Post([this, context, request, response, reactor, log, peer] {
    const grpc::Status status = SmoothBody(context, request, response, *log);
    budget_.Release(peer);
    reactor->Finish(status);
    --in_flight_;
  });
  return reactor;
}

grpc::ServerBidiReactor<v1::SmoothChunk, v1::SmoothChunk>* MotionSmootherService::SmoothChunked(
    grpc::CallbackServerContext* context) {
  grpc::Status admitted = Admit(*context);
  const std::string peer = context->peer();
  if (admitted.ok()) admitted = budget_.Acquire(peer);
  ChunkedCallDeps deps;
  deps.limits = &limits_;
  deps.calls = &calls_;
  deps.watchdog = idle_watchdog_.get();
  deps.smooth = [this, context](const v1::SmoothingOptions& options,
                                const std::vector<const v1::Track*>& in,
                                const std::vector<v1::Track*>& out,
                                std::vector<v1::TrackDiagnostics>& diagnostics) {
    return SmoothTracks(StopOf(context), options, in, out, diagnostics);
  };
  if (admitted.ok()) {
    ++in_flight_;
    deps.on_finish = [this, peer] { budget_.Release(peer); };
    deps.on_done = [this] { --in_flight_; };
  }
  return new SmoothChunkedReactor(context, std::move(deps), reporting_, admitted);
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
                                  limits_.max_streams, " (--max_streams)"));
  } else if (admitted.ok()) {
    return new SmoothStreamReactor(context, limits, in_flight_, draining_, reporting_, admitted,
                                   &open_streams_, idle_watchdog_.get());
  }
  return new SmoothStreamReactor(context, limits, in_flight_, draining_, reporting_, admitted,
                                 nullptr, nullptr);
}

MotionSmootherService::MotionSmootherService(WorkerPool& pool, ServiceLimits limits)
    : pool_(pool),
      limits_(limits),
      budget_(limits.max_concurrent_calls, limits.max_calls_per_peer),
      calls_(limits.call_threads > 0
                 ? limits.call_threads
                 : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))) {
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
