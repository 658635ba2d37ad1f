// One writer (the caller) and one reader thread on the sync ClientReaderWriter, which gRPC
// allows at the same time.
#include "client/live_stream.h"

#include "client/client.h"

namespace posefair {

absl::StatusOr<std::unique_ptr<LiveStream>> LiveStream::Open(v1::MotionSmoother::Stub& stub,
                                                             const v1::StreamConfig& config,
                                                             ResponseHandler on_response) {
  std::unique_ptr<LiveStream> s(new LiveStream(std::move(on_response)));
  s->call_ = stub.SmoothStream(&s->context_);
  v1::StreamRequest first;
  *first.mutable_config() = config;
  const bool sent = s->call_->Write(first);
  LiveStream* self = s.get();
  s->reader_ = std::thread([self] {
    v1::StreamResponse response;
    while (self->call_->Read(&response)) {
      self->on_response_(response);
      response.Clear();
    }
  });
  if (!sent) {
    const absl::Status status = s->Finish();
    return status.ok() ? absl::UnavailableError("the call ended before its config was sent")
                       : status;
  }
  return s;
}

LiveStream::~LiveStream() {
  if (!finished_) {
    Cancel();
    Finish().IgnoreError();
  }
}

bool LiveStream::Send(const v1::StreamRequest& request) { return call_->Write(request); }

absl::Status LiveStream::Finish() {
  if (finished_) return absl::FailedPreconditionError("Finish was called already");
  finished_ = true;
  call_->WritesDone();
  reader_.join();
  return FromGrpcStatus(call_->Finish());
}

}  // namespace posefair
