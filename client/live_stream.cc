// One write and one read outstanding at most; Send and Finish wait on the reactions.
#include "client/live_stream.h"

#include "absl/time/clock.h"
#include "client/client.h"

namespace posefair {

absl::StatusOr<std::unique_ptr<LiveStream>> LiveStream::Open(v1::MotionSmoother::Stub& stub,
                                                             const v1::StreamConfig& config,
                                                             ResponseHandler on_response,
                                                             const std::string& auth_token) {
  std::unique_ptr<LiveStream> s(new LiveStream(std::move(on_response)));
  s->request_id_ = Authorize(s->context_, auth_token);
  stub.async()->SmoothStream(&s->context_, s.get());
  *s->outgoing_.mutable_config() = config;
  s->writing_ = true;
  s->StartWrite(&s->outgoing_);
  s->StartRead(&s->incoming_);
  // Send and Finish start operations from outside the reactions. Without a hold, a call the
  // server had just ended could complete between their check and their Start...: gRPC then
  // destroys its stream object and the late operation wrote to freed memory (a CLI aborted at
  // exit, 1 run in ~30, when the server refused the config). The hold keeps the call open
  // until Finish has started its last operation.
  s->AddHold();
  s->StartCall();
  return s;
}

LiveStream::~LiveStream() {
  if (!finished_) {
    Cancel();
    Finish().IgnoreError();
  }
}

bool LiveStream::WaitWritable(std::unique_lock<std::mutex>& lock) {
  changed_.wait(lock, [this] { return !writing_ || done_; });
  return !done_ && !write_failed_;
}

bool LiveStream::Send(const v1::StreamRequest& request) {
  std::unique_lock<std::mutex> lock(mu_);
  if (finished_ || !WaitWritable(lock)) return false;
  outgoing_ = request;
  writing_ = true;
  StartWrite(&outgoing_);
  return true;
}

absl::Status LiveStream::Finish() {
  std::unique_lock<std::mutex> lock(mu_);
  if (finished_) return absl::FailedPreconditionError("Finish was called already");
  finished_ = true;
  if (WaitWritable(lock)) StartWritesDone();
  lock.unlock();
  RemoveHold();  // no operation starts from outside the reactions any more
  lock.lock();
  changed_.wait(lock, [this] { return done_; });
  return FromGrpcStatus(status_, request_id_);
}

void LiveStream::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  writing_ = false;
  write_failed_ = write_failed_ || !ok;
  changed_.notify_all();
}

void LiveStream::OnReadDone(bool ok) {
  if (!ok) return;  // the stream is over; OnDone follows
  on_response_(incoming_);
  incoming_.Clear();
  StartRead(&incoming_);
}

void LiveStream::OnDone(const grpc::Status& status) {
  std::lock_guard<std::mutex> lock(mu_);
  status_ = status;
  done_ = true;
  changed_.notify_all();
}

absl::Status ReplayWithReconnect(v1::MotionSmoother::Stub& stub, const v1::StreamConfig& config,
                                 const ReplayHooks& hooks, const std::string& auth_token,
                                 size_t* frames_back) {
  size_t received = 0;  // written by gRPC's thread only while a stream is open
  std::optional<size_t> total;  // known once the input ended
  absl::Status status;
  for (int attempt = 1;; ++attempt) {
    absl::StatusOr<std::unique_ptr<LiveStream>> stream = LiveStream::Open(
        stub, config,
        [&](const v1::StreamResponse& r) {
          const size_t first = received;
          for (const v1::Track& t : r.frames()) received += t.time_size();
          hooks.on_response(r, first);
        },
        auth_token);
    if (!stream.ok()) {
      status = stream.status();
      break;
    }
    const size_t opened_at = received;
    size_t sent = received;  // frames the stream took
    for (size_t k = received; !total || k < *total; ++k) {
      std::optional<v1::StreamRequest> request = hooks.frame(k);
      if (!request) {
        total = k;
        break;
      }
      if (hooks.before_send) hooks.before_send(k);
      if (!(*stream)->Send(*request)) break;
      sent = k + 1;
    }
    status = (*stream)->Finish();
    const bool all_back = total && received >= *total;
    const bool idle =
        hooks.reopen_after_idle && status.code() == absl::StatusCode::kDeadlineExceeded;
    if (idle && all_back) status = absl::OkStatus();  // the input ended while it was silent
    if (status.ok() || all_back) break;
    // Ended for idleness after it took frames (the server sends back every frame it read, so
    // sending on from `received` loses none): a new stream, neither an attempt nor a backoff.
    if (idle && sent > opened_at) {
      if (hooks.on_reconnect) hooks.on_reconnect(status, received);
      --attempt;
      continue;
    }
    if (!ServerWentAway(status) || attempt > kGoneAttempts) break;
    if (hooks.on_reconnect) hooks.on_reconnect(status, received);
    absl::SleepFor(GoneBackoff(attempt));
  }
  if (frames_back != nullptr) *frames_back = received;
  return status;
}

}  // namespace posefair
