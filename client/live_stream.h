// posefair::LiveStream: the client side of one SmoothStream call. Frames go out as the caller
// sends them; smoothed frames come back, in order, to a callback on gRPC's threads.
#ifndef POSEFAIR_CLIENT_LIVE_STREAM_H_
#define POSEFAIR_CLIENT_LIVE_STREAM_H_

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"
#include "posefair/v1/posefair.grpc.pb.h"

namespace posefair {

// On gRPC's callback API: a capture rig's process may run many streams, and a reader thread
// per stream with the sync API cost two thread hand-offs per message.
class LiveStream final : public grpc::ClientBidiReactor<v1::StreamRequest, v1::StreamResponse> {
 public:
  using ResponseHandler = std::function<void(const v1::StreamResponse&)>;

  // Opens the call and sends `config` as its first message. `on_response` runs for every
  // response until the call ends, one at a time; it must not block for long (the server stops
  // reading frames while its responses are not read).
  // `auth_token`, when not empty, goes with the call as 'authorization: Bearer TOKEN'.
  static absl::StatusOr<std::unique_ptr<LiveStream>> Open(v1::MotionSmoother::Stub& stub,
                                                          const v1::StreamConfig& config,
                                                          ResponseHandler on_response,
                                                          const std::string& auth_token = "");
  ~LiveStream() override;  // cancels the call if Finish was not called

  // Sends frames; false once the call has ended (Finish tells why). Blocks while the previous
  // message is not yet written (flow control: the server is behind).
  bool Send(const v1::StreamRequest& request);
  // Half-closes, waits for the last responses (the server's flush) and returns the call's status.
  absl::Status Finish();
  // Ends the call now; Finish then returns CANCELLED.
  void Cancel() { context_.TryCancel(); }

  void OnWriteDone(bool ok) override;
  void OnReadDone(bool ok) override;
  void OnDone(const grpc::Status& status) override;

 private:
  explicit LiveStream(ResponseHandler on_response) : on_response_(std::move(on_response)) {}
  bool WaitWritable(std::unique_lock<std::mutex>& lock);

  grpc::ClientContext context_;
  std::string request_id_;  // sent as x-request-id; named in errors
  ResponseHandler on_response_;
  v1::StreamRequest outgoing_;
  v1::StreamResponse incoming_;
  std::mutex mu_;
  std::condition_variable changed_;
  bool writing_ = false;  // a write is outstanding
  bool write_failed_ = false;
  bool done_ = false;      // OnDone ran
  bool finished_ = false;  // Finish was called
  grpc::Status status_;
};

// The frames of one track through SmoothStream, surviving a server that goes away: a stream
// ending with ServerWentAway (client.h) is opened again, on another replica when the channel's
// target has several, from the first frame not yet back, up to kGoneAttempts times, backing off
// by GoneBackoff. Every frame comes back exactly once; the new stream's window starts afresh at
// its first frame. The frames are a file's (a replay) or come as a live input gives them.
struct ReplayHooks {
  // Frame k's request, or nullopt when there is no frame k (the input ended); may block until
  // frame k is there. Asked again for frames sent before a reconnect (required).
  std::function<std::optional<v1::StreamRequest>(size_t k)> frame;
  // Runs before frame k is sent, after it was built; may block, e.g. to pace a replay in real
  // time. Optional.
  std::function<void(size_t k)> before_send;
  // Every response, with the index of the first frame it brings back (required).
  std::function<void(const v1::StreamResponse&, size_t first_frame)> on_response;
  // Told of each reconnect: the status that ended the stream and the frames back so far.
  std::function<void(const absl::Status&, size_t frames_back)> on_reconnect;
  // A live input may fall silent for longer than the server's idle limit (a tracker between
  // takes): the server then sends every frame back and ends the stream with DEADLINE_EXCEEDED.
  // When true, the next frame opens a new stream (told to on_reconnect) when the one that ended
  // took frames, as many times as it happens, instead of ending the replay.
  bool reopen_after_idle = false;
};

// OK once every frame came back; else the status that ended the last stream. `frames_back`
// (optional) receives the count that came back.
absl::Status ReplayWithReconnect(v1::MotionSmoother::Stub& stub, const v1::StreamConfig& config,
                                 const ReplayHooks& hooks, const std::string& auth_token = "",
                                 size_t* frames_back = nullptr);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_LIVE_STREAM_H_
