// The read -> smooth -> write -> read cycle of one SmoothStream call.
#include "server/smooth_stream_reactor.h"

#include "absl/strings/str_cat.h"
#include "proto/posefair/v1/chunking.h"
#include "server/call_metrics.h"

namespace posefair {

SmoothStreamReactor::SmoothStreamReactor(grpc::CallbackServerContext* context,
                                         const StreamLimits& limits, std::atomic<int>& in_flight,
                                         const std::atomic<bool>& draining,
                                         const CallReporting& reporting,
                                         const grpc::Status& admitted,
                                         std::atomic<int>* stream_slot, IdleWatchdog* watchdog)
    : context_(context),
      deadline_(context->raw_deadline()),
      limits_(limits),
      in_flight_(in_flight),
      draining_(draining),
      stream_slot_(stream_slot),
      log_("SmoothStream", *context, reporting),
      metrics_(reporting.metrics),
      watchdog_(limits.idle_timeout_seconds > 0 ? watchdog : nullptr) {
  ++in_flight_;
  if (watchdog_ != nullptr) watchdog_->Register(this);  // before mu_: the watchdog's lock order
  std::lock_guard<std::mutex> lock(mu_);
  if (!admitted.ok()) {
    End(admitted);
    return;
  }
  ReadNext();
}

void SmoothStreamReactor::ReadNext() {
  reading_ = true;
  read_started_ = std::chrono::steady_clock::now();
  StartRead(&request_);
}

void SmoothStreamReactor::CheckIdle(std::chrono::steady_clock::time_point now) {
  std::lock_guard<std::mutex> lock(mu_);
  if (ended_ || ending_ || !reading_) return;  // writing is not idling: the client is reading
  if (now - read_started_ < std::chrono::duration<double>(limits_.idle_timeout_seconds)) return;
  const grpc::Status idle(
      grpc::StatusCode::DEADLINE_EXCEEDED,
      absl::StrCat("no message for ", limits_.idle_timeout_seconds,
                   " s (the server's --stream_idle_timeout_seconds); every frame received is "
                   "back"));
  timed_out_ = true;
  if (session_ == nullptr) return End(idle);
  if (absl::Status s = session_->Finish(); !s.ok()) return End(FromAbsl(s));
  after_writes_ = idle;
  ending_ = true;
  // The read stays outstanding; gRPC allows writes and Finish beside it.
  WriteNext();
}

void SmoothStreamReactor::OnReadDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  reading_ = false;
  received_ = std::chrono::steady_clock::now();
  if (timed_out_) {
    // The stream already ended for idleness; a message that raced the watchdog was not read.
    if (ok && !ended_) {
      after_writes_ =
          grpc::Status(after_writes_.error_code(),
                       absl::StrCat(after_writes_.error_message(), "; message ", messages_,
                                    " arrived after the timeout and was not read"));
    }
    return;
  }
  if (!ok) {  // the client half-closed, or the call is over
    if (context_->IsCancelled()) return End(Stopped(deadline_));
    if (session_ == nullptr) return End(grpc::Status::OK);  // an empty stream
    if (absl::Status s = session_->Finish(); !s.ok()) return End(FromAbsl(s));
    after_writes_ = grpc::Status::OK;
    ending_ = true;
    return WriteNext();
  }
  const int64_t index = messages_++;
  if (index == 0) {
    if (!request_.has_config()) {
      return End(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                              "message 0: the first message must carry the config"));
    }
    absl::StatusOr<std::unique_ptr<StreamSession>> created =
        StreamSession::Create(request_.config(), limits_,
                              [this] { return context_->IsCancelled() || Expired(deadline_); });
    if (!created.ok()) return End(FromAbsl(created.status()));
    session_ = std::move(*created);
  } else if (request_.has_config()) {
    return End(grpc::Status(
        grpc::StatusCode::INVALID_ARGUMENT,
        absl::StrCat("message ", index, ": the config belongs in the first message only")));
  }
  const absl::Status taken = session_->Take(request_);
  if (!taken.ok()) {
    // Frames that became final before the bad one still go out, then the error.
    after_writes_ =
        taken.code() == absl::StatusCode::kCancelled ? Stopped(deadline_) : FromAbsl(taken);
    ending_ = true;
  } else if (draining_) {
    if (absl::Status s = session_->Finish(); !s.ok()) return End(FromAbsl(s));
    after_writes_ = grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                 "the server is shutting down; every frame it received is back, "
                                 "reconnect to send the rest");
    ending_ = true;
  }
  WriteNext();
}

void SmoothStreamReactor::WriteNext() {
  response_.Clear();
  if (session_->NextResponse(v1::kFramesPerChunk, &response_)) {
    response_.mutable_stats()->set_handling_seconds(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - received_).count());
    for (const v1::Track& t : response_.frames()) log_.CountOut(t.time_size());
    if (metrics_ != nullptr) metrics_->StreamStats(response_.stats());
    StartWrite(&response_);
    return;
  }
  if (ending_) return End(after_writes_);
  ReadNext();
}

void SmoothStreamReactor::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!ok)
    return End(context_->IsCancelled()
                   ? Stopped(deadline_)
                   : grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
  WriteNext();
}

void SmoothStreamReactor::End(const grpc::Status& status) {
  if (ended_) return;
  ended_ = true;
  if (session_ != nullptr) log_.Count(session_->tracks(), session_->frames_in());
  Finish(log_.Finish(status));
}

void SmoothStreamReactor::OnDone() {
  // Not under mu_: the watchdog holds its registry while it takes mu_.
  if (watchdog_ != nullptr) watchdog_->Unregister(this);
  if (stream_slot_ != nullptr) --*stream_slot_;
  --in_flight_;
  delete this;
}

}  // namespace posefair
