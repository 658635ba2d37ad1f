// The service's metrics and request ids through a real gRPC server: calls counted by RPC and
// code, refusals by the limit's flag, solves per curve, streams' lag, and the request id
// returned in trailing metadata.
#include "server/service_metrics.h"

#include <memory>
#include <regex>
#include <string>

#include "absl/time/clock.h"
#include "client/client.h"
#include "gmock/gmock.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "server/motion_smoother_service.h"
#include "server/token_authenticator.h"
#include "server/worker_pool.h"
#include "tests/support/proto_support.h"
#include "tests/support/service_fixture.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;

class ServiceMetricsTest : public ServiceFixture {
 protected:
  void SetUp() override {
    ServiceLimits limits;
    limits.max_tracks_per_request = 2;
    limits.max_frames_per_track = 5000;
    limits.max_iterations = 50;
    Start(limits, [this](MotionSmootherService& service) {
      service.set_metrics(&metrics_);
      service.set_log_calls(false);
      ServiceMetrics::ServiceState state;  // one gauge given, the others not
      state.calls_in_flight = [&service] { return service.in_flight(); };
      metrics_.SetServiceState(std::move(state));
    });
  }
  // The server stops before metrics_, which its calls count into, goes away.
  void TearDown() override { server_.reset(); }

  // The value of one sample line of the exposition ("name{labels} value"), or -1.
  double Sample(const std::string& series) const {
    const std::string text = metrics_.Exposition();
    const size_t at = text.find("\n" + series + " ");
    if (at == std::string::npos) return -1;
    return std::stod(text.substr(at + series.size() + 2));
  }

  grpc::Status Smooth(const v1::SmoothRequest& request, grpc::ClientContext* context = nullptr) {
    grpc::ClientContext own;
    v1::SmoothResponse response;
    return stub_->Smooth(context != nullptr ? context : &own, request, &response);
  }

  ServiceMetrics metrics_;
};

v1::SmoothRequest Request(int tracks, int frames) {
  v1::SmoothRequest r;
  Curve c = SyntheticCurve(frames, 0.01);
  AddNoise(c, 3, 0.002, 0.01);
  for (int i = 0; i < tracks; ++i) *r.add_tracks() = ToTrack(c, "t" + std::to_string(i));
  return r;
}

TEST_F(ServiceMetricsTest, CallsAreCountedByRpcAndCode) {
  ASSERT_TRUE(Smooth(Request(1, 500)).ok());
  v1::SmoothRequest bad = Request(1, 500);
  bad.mutable_options()->set_position_cutoff_hz(1000);  // above Nyquist
  EXPECT_EQ(Smooth(bad).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Sample(R"(posefair_requests_total{code="OK",rpc="Smooth"})"), 1);
  EXPECT_EQ(Sample(R"(posefair_requests_total{code="INVALID_ARGUMENT",rpc="Smooth"})"), 1);
  EXPECT_EQ(Sample(R"(posefair_request_duration_seconds_count{rpc="Smooth"})"), 2);
  EXPECT_EQ(Sample(R"(posefair_frames_total{direction="in",rpc="Smooth"})"), 1000);
  EXPECT_EQ(Sample(R"(posefair_frames_total{direction="out",rpc="Smooth"})"), 500);
  // One automatic track: both curves solved, chosen by GCV.
  EXPECT_EQ(Sample(R"(posefair_solve_seconds_count{curve="position"})"), 1);
  EXPECT_EQ(Sample(R"(posefair_solve_seconds_count{curve="orientation"})"), 1);
  EXPECT_GT(Sample(R"(posefair_solver_iterations_total{curve="orientation"})"), 0);
  EXPECT_EQ(Sample(R"(posefair_automatic_choices_total{bound="NONE",curve="position"})"), 1);
  // A call leaves the count just after its response is sent, so the client may look first.
  for (int i = 0; i < 200 && Sample("posefair_calls_in_flight") != 0; ++i) {
    absl::SleepFor(absl::Milliseconds(10));
  }
  EXPECT_EQ(Sample("posefair_calls_in_flight"), 0);
  EXPECT_EQ(Sample("posefair_max_concurrent_calls"), -1);  // not given: not exported
  EXPECT_GT(Sample("process_resident_memory_bytes"), 0);
  EXPECT_GT(Sample("process_open_fds"), 0);
}

TEST_F(ServiceMetricsTest, RefusalsNameTheirLimit) {
  EXPECT_EQ(Smooth(Request(3, 50)).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(Smooth(Request(1, 6000)).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  v1::SmoothRequest iterations = Request(1, 50);
  iterations.mutable_options()->set_max_iterations(500);
  EXPECT_EQ(Smooth(iterations).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(Sample(R"(posefair_refusals_total{limit="max_tracks_per_request"})"), 1);
  EXPECT_EQ(Sample(R"(posefair_refusals_total{limit="max_frames_per_track"})"), 1);
  EXPECT_EQ(Sample(R"(posefair_refusals_total{limit="max_iterations"})"), 1);
  EXPECT_EQ(ServiceMetrics::RefusedLimit("3 calls; the limit is 2 (--max_calls_per_peer)"),
            "max_calls_per_peer");
  EXPECT_EQ(ServiceMetrics::RefusedLimit("Received message larger than max"), "other");
}

TEST_F(ServiceMetricsTest, AuthenticationFailuresAndTheStreamLimit) {
  EXPECT_EQ(Sample("posefair_authentication_failures_total"), 0);  // exported from the start
  const TokenAuthenticator tokens({"secret"});
  ServiceLimits limits;
  limits.max_streams = 0;
  Start(limits, [&](MotionSmootherService& service) {
    service.set_metrics(&metrics_);
    service.set_log_calls(false);
    service.set_authenticator(&tokens);
  });
  EXPECT_EQ(Smooth(Request(1, 50)).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Sample("posefair_authentication_failures_total"), 1);
  EXPECT_EQ(Sample(R"(posefair_requests_total{code="UNAUTHENTICATED",rpc="Smooth"})"), 1);
  grpc::ClientContext context;
  context.AddMetadata("authorization", "Bearer secret");
  auto call = stub_->SmoothStream(&context);
  v1::StreamResponse response;
  EXPECT_FALSE(call->Read(&response));
  EXPECT_EQ(call->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(Sample(R"(posefair_refusals_total{limit="max_streams"})"), 1);
  server_.reset();  // before `tokens` goes
}

TEST_F(ServiceMetricsTest, StreamsCountFramesAndLag) {
  Curve c = SyntheticCurve(300, 0.01);
  v1::StreamConfig config;
  config.set_lag_seconds(0.05);
  config.mutable_options()->set_position_cutoff_hz(5);
  config.mutable_options()->set_orientation_cutoff_hz(5);
  // Runs of 10 frames (300 frames: small enough to write all before reading).
  grpc::ClientContext context;
  auto call = stub_->SmoothStream(&context);
  for (size_t begin = 0; begin < c.frames(); begin += 10) {
    v1::StreamRequest request;
    if (begin == 0) *request.mutable_config() = config;
    *request.add_frames() = ToTrack(Frames(c, begin, begin + 10), "hmd");
    ASSERT_TRUE(call->Write(request));
  }
  call->WritesDone();
  int64_t back = 0;
  for (v1::StreamResponse response; call->Read(&response);) {
    for (const v1::Track& t : response.frames()) back += t.time_size();
  }
  const grpc::Status status = call->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(back, 300);
  EXPECT_EQ(Sample(R"(posefair_requests_total{code="OK",rpc="SmoothStream"})"), 1);
  EXPECT_EQ(Sample(R"(posefair_frames_total{direction="in",rpc="SmoothStream"})"), 300);
  EXPECT_EQ(Sample(R"(posefair_frames_total{direction="out",rpc="SmoothStream"})"), 300);
  EXPECT_GT(Sample("posefair_stream_lag_seconds_count"), 0);
  EXPECT_GT(Sample("posefair_stream_pending_frames_count"), 0);
}

TEST_F(ServiceMetricsTest, TheRequestIdComesBack) {
  grpc::ClientContext named;
  named.AddMetadata("x-request-id", "render-farm-job-17");
  ASSERT_TRUE(Smooth(Request(1, 50), &named).ok());
  const auto& trailing = named.GetServerTrailingMetadata();
  ASSERT_EQ(trailing.count("x-request-id"), 1u);
  EXPECT_EQ(std::string(trailing.find("x-request-id")->second.data(),
                        trailing.find("x-request-id")->second.size()),
            "render-farm-job-17");
  // None, or one that is not printable: the server makes one.
  for (const char* sent : {"", "has space"}) {
    grpc::ClientContext context;
    if (*sent != 0) context.AddMetadata("x-request-id", sent);
    v1::SmoothRequest bad = Request(1, 50);
    bad.mutable_options()->set_alpha(-1);
    EXPECT_EQ(Smooth(bad, &context).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    const auto it = context.GetServerTrailingMetadata().find("x-request-id");
    ASSERT_NE(it, context.GetServerTrailingMetadata().end());
    EXPECT_TRUE(std::regex_match(std::string(it->second.data(), it->second.size()),
                                 std::regex("[0-9a-f]{16}")));
  }
  // posefair::Client sends one and names it in errors.
  v1::SmoothingOptions negative;
  negative.set_alpha(-1);
  absl::StatusOr<v1::SmoothResponse> r =
      Client(channel_).Smooth({Request(1, 50).tracks(0)}, negative);
  EXPECT_THAT(std::string(r.status().message()), ::testing::MatchesRegex(".*\\(request id [0-9a-f]{16}\\)"));
}

}  // namespace
}  // namespace posefair::testing
