// posefair::Client against the in-process service: large requests go through SmoothChunked by
// themselves and come back exactly as a single Smooth call would return them.
#include "client/client.h"

#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "server/motion_smoother_service.h"
#include "tests/support/proto_support.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {


class ClientTest : public ::testing::Test {
 protected:
  // The service's message limit matches the transport's below.
  static ServiceLimits Limits() {
    ServiceLimits l;
    l.max_message_bytes = 64 << 20;
    return l;
  }
  ClientTest() : service_(pool_, Limits()) {
    grpc::ServerBuilder builder;
    builder.RegisterService(&service_);
    builder.SetMaxReceiveMessageSize(64 << 20);  // so the single call can be compared
    builder.SetMaxSendMessageSize(64 << 20);
    server_ = builder.BuildAndStart();
  }
  std::shared_ptr<grpc::Channel> Channel() {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    args.SetMaxSendMessageSize(64 << 20);
    return server_->InProcessChannel(args);
  }
  WorkerPool pool_{1};
  MotionSmootherService service_;
  std::unique_ptr<grpc::Server> server_;
};

TEST_F(ClientTest, ChunkedAndSingleCallsAgree) {
  Curve a = SyntheticCurve(120000, 0.001);
  AddNoise(a, 1, 0.002, 0.005);
  Curve b = SyntheticCurve(5000, 0.01);
  AddNoise(b, 2, 0.002, 0.005);
  const std::vector<v1::Track> tracks = {ToTrack(a, "a"), ToTrack(b, "b")};
  v1::SmoothingOptions options;
  options.set_position_cutoff_hz(4);
  Client single(Channel());
  single.set_max_message_bytes(64u << 20);
  Client chunked(Channel());  // 8 MB of request: over its 3 MiB default, so chunked
  absl::StatusOr<v1::SmoothResponse> r1 = single.Smooth(tracks, options);
  absl::StatusOr<v1::SmoothResponse> r2 = chunked.Smooth(tracks, options);
  ASSERT_TRUE(r1.ok()) << r1.status();
  ASSERT_TRUE(r2.ok()) << r2.status();
  ASSERT_EQ(r2->tracks_size(), 2);
  ASSERT_EQ(r2->diagnostics_size(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(r2->tracks(i).name(), tracks[i].name());
    ASSERT_EQ(r2->tracks(i).time_size(), tracks[i].time_size());
    for (int k = 0; k < tracks[i].time_size(); ++k) {
      ASSERT_EQ(r2->tracks(i).time(k), tracks[i].time(k));
    }
    ASSERT_EQ(r2->tracks(i).position_size(), r1->tracks(i).position_size());
    for (int k = 0; k < r1->tracks(i).position_size(); ++k) {
      ASSERT_EQ(r2->tracks(i).position(k), r1->tracks(i).position(k));
    }
    for (int k = 0; k < r1->tracks(i).orientation_size(); ++k) {
      ASSERT_EQ(r2->tracks(i).orientation(k), r1->tracks(i).orientation(k));
    }
    EXPECT_EQ(r2->diagnostics(i).name(), tracks[i].name());
  }
}

TEST_F(ClientTest, ErrorsKeepTheirCode) {
  Curve a = SyntheticCurve(50, 0.01);
  a.time[10] = a.time[9] - 1;
  Client client(server_->InProcessChannel(grpc::ChannelArguments()));
  absl::StatusOr<v1::SmoothResponse> r = client.Smooth({ToTrack(a, "a")}, {});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("frame 10"), std::string::npos);
}

}  // namespace
}  // namespace posefair::testing
