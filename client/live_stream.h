// posefair::LiveStream: the client side of one SmoothStream call. Frames go out as the caller
// sends them; smoothed frames come back on a reader thread, in order, to a callback.
#ifndef POSEFAIR_CLIENT_LIVE_STREAM_H_
#define POSEFAIR_CLIENT_LIVE_STREAM_H_

#include <functional>
#include <memory>
#include <thread>

#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"
#include "posefair/v1/posefair.grpc.pb.h"

namespace posefair {

class LiveStream {
 public:
  using ResponseHandler = std::function<void(const v1::StreamResponse&)>;

  // Opens the call and sends `config` as its first message. `on_response` runs on the reader
  // thread for every response until the call ends; it must not block for long (the server
  // stops reading frames while its responses are not read).
  static absl::StatusOr<std::unique_ptr<LiveStream>> Open(v1::MotionSmoother::Stub& stub,
                                                          const v1::StreamConfig& config,
                                                          ResponseHandler on_response);
  ~LiveStream();  // cancels the call if Finish was not called

  // Sends frames; false once the call has ended (Finish tells why). Blocks while the server's
  // flow-control window is full.
  bool Send(const v1::StreamRequest& request);
  // Half-closes, waits for the last responses (the server's flush) and returns the call's status.
  absl::Status Finish();
  // Ends the call now; Finish then returns CANCELLED.
  void Cancel() { context_.TryCancel(); }

 private:
  explicit LiveStream(ResponseHandler on_response) : on_response_(std::move(on_response)) {}

  grpc::ClientContext context_;
  ResponseHandler on_response_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>> call_;
  std::thread reader_;
  bool finished_ = false;
};

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_LIVE_STREAM_H_
