// The read* -> solve -> write* cycle of one SmoothChunked call.
#include "server/smooth_chunked_reactor.h"

#include "absl/strings/str_cat.h"

namespace posefair {

SmoothChunkedReactor::SmoothChunkedReactor(grpc::CallbackServerContext* context,
                                           ChunkedCallDeps deps,
                                           const CallReporting& reporting,
                                           const grpc::Status& admitted)
    : context_(context),
      deadline_(context->raw_deadline()),
      deps_(std::move(deps)),
      log_("SmoothChunked", *context, reporting),
      gatherer_(*deps_.limits) {
  if (deps_.limits->stream_idle_timeout_seconds <= 0) deps_.watchdog = nullptr;
  if (deps_.watchdog != nullptr) deps_.watchdog->Register(this);  // before mu_: lock order
  std::lock_guard<std::mutex> lock(mu_);
  if (!admitted.ok()) {
    End(admitted);
    return;
  }
  ReadNext();
}

void SmoothChunkedReactor::ReadNext() {
  reading_ = true;
  read_started_ = std::chrono::steady_clock::now();
  StartRead(&chunk_);
}

void SmoothChunkedReactor::CheckIdle(std::chrono::steady_clock::time_point now) {
  std::lock_guard<std::mutex> lock(mu_);
  const double limit = deps_.limits->stream_idle_timeout_seconds;
  if (ended_ || !reading_ || now - read_started_ < std::chrono::duration<double>(limit)) return;
  // The read stays outstanding; gRPC allows Finish beside it.
  End(grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                   absl::StrCat("no chunk for ", limit, " s after chunk ", index_,
                                " (the server's --stream_idle_timeout_seconds); nothing was "
                                "smoothed")));
}

void SmoothChunkedReactor::OnReadDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  reading_ = false;
  if (ended_) return;
  if (!ok) {  // the client half-closed, or the call is over
    if (context_->IsCancelled()) return End(Stopped(deadline_));
    deps_.calls->Post([this] { Solve(); });
    return;
  }
  bool new_track = false;
  if (grpc::Status s = gatherer_.Take(chunk_, index_++, new_track); !s.ok()) return End(s);
  log_.Count(new_track ? 1 : 0, chunk_.track().time_size());
  ReadNext();
}

void SmoothChunkedReactor::Solve() {
  const std::vector<v1::Track>& tracks = gatherer_.tracks();
  std::vector<const v1::Track*> in;
  std::vector<v1::Track*> out;
  results_.resize(tracks.size());
  for (size_t i = 0; i < tracks.size(); ++i) {
    in.push_back(&tracks[i]);
    out.push_back(&results_[i]);
  }
  const grpc::Status status = deps_.smooth(gatherer_.options(), in, out, diagnostics_);
  std::lock_guard<std::mutex> lock(mu_);
  if (!status.ok()) return End(status);
  for (const v1::TrackDiagnostics& d : diagnostics_) log_.AddSolveSeconds(d.solve_seconds());
  for (const v1::Track& t : tracks) log_.CountOut(t.time_size());
  WriteNext();
}

void SmoothChunkedReactor::WriteNext() {
  if (ended_) return;
  if (!replies_.Next(&reply_)) return End(grpc::Status::OK);
  StartWrite(&reply_);
}

void SmoothChunkedReactor::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!ok) return End(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
  WriteNext();
}

void SmoothChunkedReactor::End(const grpc::Status& status) {
  if (ended_) return;
  ended_ = true;
  if (deps_.on_finish) deps_.on_finish();
  Finish(log_.Finish(status));
}

void SmoothChunkedReactor::OnDone() {
  // Not under mu_: the watchdog holds its registry while it takes mu_.
  if (deps_.watchdog != nullptr) deps_.watchdog->Unregister(this);
  if (deps_.on_done) deps_.on_done();
  delete this;
}

}  // namespace posefair
