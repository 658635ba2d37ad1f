// The service over a real loopback server: round trips equal the core's own results, every
// error maps to its status code with track, frame and field named, limits and deadlines hold.
#include "server/motion_smoother_service.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "client/client.h"
#include "core/batch/internal/cross_validation.h"
#include "core/batch/smoother.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/proto_support.h"
#include "tests/support/service_fixture.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;

class ServiceTest : public ServiceFixture {
 protected:
  grpc::Status Call(const v1::SmoothRequest& request, v1::SmoothResponse* response,
                    std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + timeout);
    return stub_->Smooth(&context, request, response);
  }
};

TEST_F(ServiceTest, MultiTrackRoundTripEqualsTheCore) {
  Curve a = SyntheticCurve(500, 0.01);
  AddNoise(a, 1, 0.002, 0.01);
  const Curve b = LoadTum(BundledDataPath("freiburg1_xyz-groundtruth.txt"));
  Curve c = SyntheticCurve(300, 0.004, false, true);  // orientation only
  AddNoise(c, 2, 0, 0.01);
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(a, "head");
  *request.add_tracks() = ToTrack(b, "camera");
  *request.add_tracks() = ToTrack(c, "controller");
  request.mutable_options()->set_position_cutoff_hz(5);
  v1::SmoothResponse response;
  const grpc::Status status = Call(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(response.tracks_size(), 3);
  ASSERT_EQ(response.diagnostics_size(), 3);
  SmoothingOptions o;
  o.position_cutoff_hz = 5;
  const Curve* inputs[3] = {&a, &b, &c};
  for (int i = 0; i < 3; ++i) {
    const v1::Track& out = response.tracks(i);
    EXPECT_EQ(out.name(), request.tracks(i).name());
    ASSERT_EQ(out.time_size(), static_cast<int>(inputs[i]->frames()));
    for (int k = 0; k < out.time_size(); ++k) EXPECT_EQ(out.time(k), inputs[i]->time[k]);
    TrackSummary s;
    const Curve expected = Smooth(*inputs[i], o, &s);
    ASSERT_EQ(out.position_size(), static_cast<int>(expected.position.size()));
    ASSERT_EQ(out.orientation_size(), static_cast<int>(expected.orientation.size()));
    for (int k = 0; k < out.position_size(); ++k) EXPECT_EQ(out.position(k), expected.position[k]);
    for (int k = 0; k < out.orientation_size(); ++k) {
      EXPECT_EQ(out.orientation(k), expected.orientation[k]);
    }
    const v1::TrackDiagnostics& d = response.diagnostics(i);
    EXPECT_EQ(d.name(), out.name());
    EXPECT_EQ(d.frames(), s.frames);
    EXPECT_EQ(d.orientation().converged(), s.orientation.converged);
    EXPECT_DOUBLE_EQ(d.orientation().objective(), s.orientation.objective);
    EXPECT_EQ(d.has_position(), s.position.present);
  }
}

// The default mode fits a long track's two curves at once on the service's pool, and each
// curve's GCV grids in two jobs, inside the request's own track jobs on the same pool: the output
// still equals the core's one after the other, bit for bit, with more tracks than workers.
TEST_F(ServiceTest, DefaultModeTracksWithBothCurvesAtOnceEqualTheCore) {
  v1::SmoothRequest request;
  std::vector<Curve> inputs;
  const int frames = static_cast<int>(std::max(kParallelCurveFrames, kParallelGridInstants)) + 500;
  for (unsigned seed = 0; seed < 3; ++seed) {
    Curve c = SyntheticCurve(frames, 0.002);
    AddNoise(c, 20 + seed, 0.002, 0.01);
    *request.add_tracks() = ToTrack(c, "track" + std::to_string(seed));
    inputs.push_back(std::move(c));
  }
  v1::SmoothResponse response;
  const grpc::Status status = Call(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(response.tracks_size(), 3);
  for (int i = 0; i < 3; ++i) {
    TrackSummary s;
    const Curve expected = Smooth(inputs[i], SmoothingOptions(), &s);
    EXPECT_EQ(s.orientation.weight_choice, WeightChoice::kAutomatic);
    const v1::Track& out = response.tracks(i);
    ASSERT_EQ(out.position_size(), static_cast<int>(expected.position.size()));
    ASSERT_EQ(out.orientation_size(), static_cast<int>(expected.orientation.size()));
    for (int k = 0; k < out.position_size(); ++k) EXPECT_EQ(out.position(k), expected.position[k]);
    for (int k = 0; k < out.orientation_size(); ++k) {
      EXPECT_EQ(out.orientation(k), expected.orientation[k]);
    }
    EXPECT_DOUBLE_EQ(response.diagnostics(i).orientation().objective(), s.orientation.objective);
  }
}

TEST_F(ServiceTest, BadInputIsInvalidArgumentNamingTrackFrameAndField) {
  Curve a = SyntheticCurve(50, 0.01);
  a.orientation[4 * 17] = 0.5;  // not unit
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(SyntheticCurve(50, 0.01), "fine");
  *request.add_tracks() = ToTrack(a, "broken");
  v1::SmoothResponse response;
  const grpc::Status status = Call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("track \"broken\""));
  EXPECT_THAT(status.error_message(), HasSubstr("frame 17"));
  EXPECT_THAT(status.error_message(), HasSubstr("orientation"));

  request.Clear();
  *request.add_tracks() = ToTrack(SyntheticCurve(50, 0.01), "x");
  request.mutable_options()->set_alpha(1e-6);
  request.mutable_options()->set_position_cutoff_hz(3);
  EXPECT_EQ(Call(request, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// Per-track options over the request's, and pinned frames, through Smooth and (with the
// chunk offsets) through the client's SmoothChunked: equal to the core with the same options.
TEST_F(ServiceTest, PerTrackOptionsAndPinnedFramesEqualTheCore) {
  Curve hips = SyntheticCurve(300, 0.01), hand = SyntheticCurve(300, 0.01);
  AddNoise(hips, 5, 0.003, 0.01);
  AddNoise(hand, 6, 0.003, 0.01);
  v1::SmoothRequest request;
  request.mutable_options()->set_position_cutoff_hz(3);
  request.mutable_options()->set_orientation_cutoff_hz(3);
  *request.add_tracks() = ToTrack(hips, "hips");
  v1::Track* h = request.add_tracks();
  *h = ToTrack(hand, "hand");
  h->mutable_options()->set_position_cutoff_hz(9);
  for (int k : {0, 100, 101, 299}) h->add_pinned_frames(k);
  v1::SmoothResponse response;
  const grpc::Status status = Call(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  SmoothingOptions o;
  o.position_cutoff_hz = 3;
  o.orientation_cutoff_hz = 3;
  const Curve hips_expected = Smooth(hips, o);
  o.position_cutoff_hz = 9;
  std::vector<uint8_t> pinned(300, 0);
  pinned[0] = pinned[100] = pinned[101] = pinned[299] = 1;
  Curve hand_expected = hand;
  TrackView view = hand.view();
  view.pinned = pinned;
  ASSERT_TRUE(SmoothTrack(view, o, TrackOutput{absl::MakeSpan(hand_expected.position),
                                               absl::MakeSpan(hand_expected.orientation)})
                  .ok());
  for (int i = 0; i < 900; ++i) {
    ASSERT_EQ(response.tracks(0).position(i), hips_expected.position[i]);
    ASSERT_EQ(response.tracks(1).position(i), hand_expected.position[i]);
  }
  for (int d = 0; d < 3; ++d) EXPECT_EQ(response.tracks(1).position(300 + d), hand.position[300 + d]);
  EXPECT_NEAR(response.diagnostics(1).position().cutoff_hz(), 9, 1e-9);
  EXPECT_NEAR(response.diagnostics(0).position().cutoff_hz(), 3, 1e-9);

  // Past a chunk boundary: the client cuts pins per chunk and the server puts them back.
  const int n = 90000;
  Curve c = SyntheticCurve(n, 0.001, true, false);
  AddNoise(c, 7, 0.002, 0);
  v1::Track track = ToTrack(c, "long");
  track.mutable_options()->set_position_cutoff_hz(5);
  for (int k : {10, 40000, 85000}) track.add_pinned_frames(k);
  Client client(channel_);
  client.set_max_message_bytes(1 << 20);  // 90000 frames: SmoothChunked, runs of 40000
  absl::StatusOr<v1::SmoothResponse> chunked = client.Smooth({track}, v1::SmoothingOptions());
  ASSERT_TRUE(chunked.ok()) << chunked.status();
  for (int k : {10, 40000, 85000}) {
    EXPECT_EQ(chunked->tracks(0).position(3 * k), c.position[3 * k]) << k;
  }
  EXPECT_NE(chunked->tracks(0).position(3 * 39999), c.position[3 * 39999]);
  EXPECT_NEAR(chunked->diagnostics(0).position().cutoff_hz(), 5, 1e-9);
}

TEST_F(ServiceTest, BadPinsAndTrackOptionsNameTheTrack) {
  v1::SmoothRequest request;
  v1::Track* t = request.add_tracks();
  *t = ToTrack(SyntheticCurve(50, 0.01), "arm");
  t->add_pinned_frames(50);
  v1::SmoothResponse response;
  grpc::Status status = Call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("track \"arm\" (index 0)"));
  EXPECT_THAT(status.error_message(), HasSubstr("pinned_frames[0]: frame 50 is out of range"));
  t->clear_pinned_frames();
  t->mutable_options()->set_method(static_cast<v1::Method>(9));
  status = Call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("track \"arm\" (index 0): options method"));
  t->mutable_options()->set_method(v1::METHOD_EXACT);
  t->mutable_options()->set_max_iterations(1 << 30);
  EXPECT_EQ(Call(request, &response).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

// An enum value from a newer client is refused by name, not silently read as the default.
TEST_F(ServiceTest, UnknownEnumValuesAreInvalidArgumentNamingTheField) {
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(SyntheticCurve(50, 0.01), "x");
  v1::SmoothResponse response;
  ASSERT_TRUE(Call(request, &response).ok());
  const auto refused = [&](const char* field) {
    const grpc::Status status = Call(request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << field;
    EXPECT_THAT(status.error_message(), HasSubstr(std::string(field) + ": unknown value 9"));
  };
  request.mutable_options()->set_robust_loss(static_cast<v1::RobustLoss>(9));
  refused("robust_loss");
  request.mutable_options()->clear_robust_loss();
  request.mutable_options()->set_method(static_cast<v1::Method>(9));
  refused("method");
  request.mutable_options()->clear_method();
  request.mutable_options()->set_output_sign(static_cast<v1::OutputSign>(9));
  refused("output_sign");
}

TEST_F(ServiceTest, LimitsAreResourceExhausted) {
  ServiceLimits limits;
  limits.max_frames_per_request = 100;
  limits.max_tracks_per_request = 2;
  Start(limits);
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(SyntheticCurve(101, 0.01), "long");
  v1::SmoothResponse response;
  EXPECT_EQ(Call(request, &response).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  request.Clear();
  for (int i = 0; i < 3; ++i) *request.add_tracks() = ToTrack(SyntheticCurve(10, 0.01), "t");
  EXPECT_EQ(Call(request, &response).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST_F(ServiceTest, PerTrackAndIterationLimits) {
  ServiceLimits limits;
  limits.max_frames_per_track = 50;
  limits.max_iterations = 1000;
  Start(limits);
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(SyntheticCurve(40, 0.01), "short");
  *request.add_tracks() = ToTrack(SyntheticCurve(60, 0.01), "long");
  v1::SmoothResponse response;
  grpc::Status s = Call(request, &response);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(s.error_message(), HasSubstr("track \"long\" (index 1): 60 frames"));
  request.mutable_tracks()->RemoveLast();
  EXPECT_TRUE(Call(request, &response).ok());
  request.mutable_options()->set_max_iterations(5000);
  s = Call(request, &response);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(s.error_message(), HasSubstr("max_iterations 5000; the limit is 1000"));
  // SmoothChunked counts a track over its chunks.
  Client client(channel_);
  client.set_max_message_bytes(1000);  // forces chunks of a few frames
  const absl::StatusOr<v1::SmoothResponse> chunked =
      client.Smooth({ToTrack(SyntheticCurve(60, 0.01), "long")}, {});
  EXPECT_EQ(chunked.status().code(), absl::StatusCode::kResourceExhausted) << chunked.status();
}

TEST_F(ServiceTest, DeadlineStopsTheSolver) {
  Curve big = SyntheticCurve(80000, 0.001, false, true);  // 3.2 MB: under the 4 MiB limit
  AddNoise(big, 3, 0, 0.01);
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(big, "big");
  request.mutable_options()->set_method(v1::METHOD_GRADIENT_DESCENT);  // slow on purpose
  v1::SmoothResponse response;
  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status status = Call(request, &response, std::chrono::milliseconds(300));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_LT(seconds, 5.0);
  // The server is free again: a small call goes through at once.
  v1::SmoothRequest small;
  *small.add_tracks() = ToTrack(SyntheticCurve(100, 0.01), "small");
  EXPECT_TRUE(Call(small, &response, std::chrono::seconds(5)).ok());
}

// Splits a track into runs of `per_chunk` frames, as a client must for long captures.
std::vector<v1::SmoothChunk> Chunks(const v1::Track& t, int per_chunk) {
  std::vector<v1::SmoothChunk> chunks;
  for (int begin = 0; begin < t.time_size(); begin += per_chunk) {
    const int end = std::min(t.time_size(), begin + per_chunk);
    v1::SmoothChunk c;
    v1::Track* part = c.mutable_track();
    part->set_name(t.name());
    part->mutable_time()->Add(t.time().begin() + begin, t.time().begin() + end);
    if (t.position_size() > 0) {
      part->mutable_position()->Add(t.position().begin() + 3 * begin,
                                    t.position().begin() + 3 * end);
    }
    if (t.orientation_size() > 0) {
      part->mutable_orientation()->Add(t.orientation().begin() + 4 * begin,
                                       t.orientation().begin() + 4 * end);
    }
    chunks.push_back(std::move(c));
  }
  return chunks;
}

TEST_F(ServiceTest, MillionFramesThroughSmoothChunkedWithDefaultLimits) {
  const int n = 1000000;
  Curve c = SyntheticCurve(n, 0.001);
  AddNoise(c, 4, 0.002, 0.005);
  const v1::Track track = ToTrack(c, "mocap");
  std::vector<v1::SmoothChunk> chunks = Chunks(track, 40000);
  chunks[0].mutable_options()->set_orientation_cutoff_hz(8);
  grpc::ClientContext context;
  auto stream = stub_->SmoothChunked(&context);
  for (const v1::SmoothChunk& chunk : chunks) ASSERT_TRUE(stream->Write(chunk));
  stream->WritesDone();
  v1::Track back;
  v1::SmoothChunk reply;
  int replies = 0;
  bool diagnostics = false;
  while (stream->Read(&reply)) {
    ++replies;
    EXPECT_EQ(reply.track().name(), "mocap");
    EXPECT_LT(reply.ByteSizeLong(), 4u << 20);
    back.mutable_time()->MergeFrom(reply.track().time());
    back.mutable_position()->MergeFrom(reply.track().position());
    back.mutable_orientation()->MergeFrom(reply.track().orientation());
    diagnostics = reply.has_diagnostics();  // only the last chunk carries them
  }
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_GT(replies, 1);
  EXPECT_TRUE(diagnostics);
  ASSERT_EQ(back.time_size(), n);
  for (int k = 0; k < n; ++k) ASSERT_EQ(back.time(k), c.time[k]);
  SmoothingOptions o;
  o.orientation_cutoff_hz = 8;
  const Curve expected = Smooth(c, o);
  ASSERT_EQ(back.position_size(), 3 * n);
  ASSERT_EQ(back.orientation_size(), 4 * n);
  for (int i = 0; i < 3 * n; i += 9973) EXPECT_EQ(back.position(i), expected.position[i]);
  for (int i = 0; i < 4 * n; i += 9973) EXPECT_EQ(back.orientation(i), expected.orientation[i]);
}

TEST_F(ServiceTest, ChunkedCallsRejectInterleavedTracks) {
  const v1::Track a = ToTrack(SyntheticCurve(100, 0.01), "a");
  const v1::Track b = ToTrack(SyntheticCurve(100, 0.01), "b");
  std::vector<v1::SmoothChunk> ca = Chunks(a, 50), cb = Chunks(b, 50);
  grpc::ClientContext context;
  auto stream = stub_->SmoothChunked(&context);
  stream->Write(ca[0]);
  stream->Write(cb[0]);
  stream->Write(ca[1]);  // "a" again after "b"
  stream->WritesDone();
  v1::SmoothChunk reply;
  while (stream->Read(&reply)) {
  }
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("chunk 2"));
}

TEST_F(ServiceTest, ClientCancellationStopsTheSolver) {
  Curve big = SyntheticCurve(80000, 0.001, false, true);
  AddNoise(big, 5, 0, 0.01);
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(big, "big");
  request.mutable_options()->set_method(v1::METHOD_GRADIENT_DESCENT);  // slow on purpose
  grpc::ClientContext context;
  v1::SmoothResponse response;
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    context.TryCancel();
  });
  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status status = stub_->Smooth(&context, request, &response);
  canceller.join();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED);
  // The server's worker comes free: the next call is served at once (a generous bound; the
  // solver itself polls every 4096 instants).
  v1::SmoothRequest small;
  *small.add_tracks() = ToTrack(SyntheticCurve(100, 0.01), "small");
  EXPECT_TRUE(Call(small, &response, std::chrono::seconds(5)).ok());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

TEST_F(ServiceTest, HealthServiceAnswersServing) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::ClientContext context;
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  ASSERT_TRUE(health->Check(&context, request, &response).ok());
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

}  // namespace
}  // namespace posefair::testing

namespace posefair::testing {
namespace {

// The calls of one SmoothChunked stream: its chunks in, its status and the tracks back.
grpc::Status RunChunked(v1::MotionSmoother::Stub& stub, const std::vector<v1::SmoothChunk>& in,
                        std::vector<std::string>* names) {
  grpc::ClientContext context;
  auto stream = stub.SmoothChunked(&context);
  for (const v1::SmoothChunk& chunk : in) stream->Write(chunk);
  stream->WritesDone();
  v1::SmoothChunk reply;
  while (stream->Read(&reply)) {
    if (names != nullptr && reply.has_diagnostics()) names->push_back(reply.track().name());
  }
  return stream->Finish();
}

TEST_F(ServiceTest, AnOptionsOnlyFirstChunkStartsNoTrack) {
  v1::SmoothChunk options;
  options.mutable_options()->set_position_cutoff_hz(4);
  std::vector<v1::SmoothChunk> chunks = {options};
  for (const v1::SmoothChunk& c : Chunks(ToTrack(SyntheticCurve(100, 0.01), "a"), 40)) {
    chunks.push_back(c);
  }
  std::vector<std::string> names;
  const grpc::Status status = RunChunked(*stub_, chunks, &names);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(names, std::vector<std::string>{"a"});
}

TEST_F(ServiceTest, AnOversizedRequestIsToldToUseSmoothChunked) {
  ServiceLimits limits;
  limits.max_message_bytes = 10000;
  Start(limits);
  v1::SmoothRequest request;
  *request.add_tracks() = ToTrack(SyntheticCurve(1000, 0.01), "big");
  v1::SmoothResponse response;
  grpc::ClientContext context;
  const grpc::Status status = stub_->Smooth(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(status.error_message(), ::testing::HasSubstr("with SmoothChunked"));
}

// An idle SmoothChunked call holds a slot, not a thread: others are served beside it; a peer
// past its bound is refused with the limit named; the idle call ends after the idle limit.
TEST_F(ServiceTest, IdleChunkedCallsAreBoundedPerPeerAndTimeOut) {
  ServiceLimits limits;
  limits.max_calls_per_peer = 2;
  limits.stream_idle_timeout_seconds = 0.5;
  Start(limits);
  grpc::ClientContext idle1, idle2, third;
  auto s1 = stub_->SmoothChunked(&idle1);
  auto s2 = stub_->SmoothChunked(&idle2);
  ASSERT_TRUE(s1->Write(Chunks(ToTrack(SyntheticCurve(10, 0.01), "x"), 10)[0]));
  ASSERT_TRUE(s2->Write(Chunks(ToTrack(SyntheticCurve(10, 0.01), "y"), 10)[0]));
  // The server may take calls up in any order: the third opens once it holds the first two.
  for (int i = 0; i < 200 && service_->in_flight() < 2; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(service_->in_flight(), 2);
  auto s3 = stub_->SmoothChunked(&third);
  s3->WritesDone();
  v1::SmoothChunk reply;
  while (s3->Read(&reply)) {
  }
  const grpc::Status refused = s3->Finish();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), ::testing::HasSubstr("--max_calls_per_peer"));
  for (auto* s : {&s1, &s2}) {
    while ((*s)->Read(&reply)) {
    }
    const grpc::Status ended = (*s)->Finish();
    EXPECT_EQ(ended.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << ended.error_message();
    EXPECT_THAT(ended.error_message(), ::testing::HasSubstr("--stream_idle_timeout_seconds"));
  }
  // The slots are back.
  std::vector<std::string> names;
  EXPECT_TRUE(RunChunked(*stub_, Chunks(ToTrack(SyntheticCurve(50, 0.01), "z"), 50), &names).ok());
}

}  // namespace
}  // namespace posefair::testing
