// posefair-server as a process: it reports its port, answers health, and on SIGTERM stops
// accepting, lets an in-flight call finish and exits 0.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <vector>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "client/client.h"
#include "client/live_stream.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/proto_support.h"
#include "tests/support/server_process.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

// The server under test, as built.
class TestServer : public ServerProcess {
 public:
  TestServer() : ServerProcess(POSEFAIR_SERVER) {}
};


TEST(ServerProcessTest, HealthThenGracefulStopWithACallInFlight) {
  TestServer server;
  ASSERT_GT(server.port(), 0);
  const std::string target = "127.0.0.1:" + std::to_string(server.port());
  auto channel = grpc::CreateChannel(target, grpc::InsecureChannelCredentials());
  ASSERT_TRUE(CheckHealth(channel, absl::Seconds(5)).ok());
  // Probes and meshes ask by service name too.
  EXPECT_TRUE(CheckHealth(channel, absl::Seconds(5), "posefair.v1.MotionSmoother").ok());
  // The CLI's health command.
  EXPECT_EQ(std::system((std::string(POSEFAIR_CLI) + " health --server " + target).c_str()), 0);
  const std::string out = ::testing::TempDir() + "/remote_out_" + std::to_string(getpid()) + ".txt";
  // Batch and live smoothing (the callback-API handler in the real binary) through --server.
  for (const char* command : {"smooth", "stream"}) {
    EXPECT_EQ(std::system((std::string(POSEFAIR_CLI) + " " + command + " " +
                           BundledDataPath("freiburg1_xyz-groundtruth.txt") + " --server " +
                           target + " -o " + out + " 2>/dev/null")
                              .c_str()),
              0)
        << command;
    EXPECT_EQ(LoadTum(out).frames(), 3000u) << command;
  }

  // A call that takes a while (the paper's method, 300 iterations on 20k frames).
  Curve c = SyntheticCurve(20000, 0.01, false, true);
  AddNoise(c, 1, 0, 0.01);
  v1::SmoothingOptions options;
  options.set_method(v1::METHOD_GRADIENT_DESCENT);
  options.set_max_iterations(300);
  options.set_orientation_cutoff_hz(6);  // one solve of the paper's method, not the default's rounds
  absl::StatusOr<v1::SmoothResponse> result;
  std::thread call([&] { result = Client(channel).Smooth({ToTrack(c, "t")}, options); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server.Signal(SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // New calls are refused while the accepted one finishes.
  absl::StatusOr<v1::SmoothResponse> late =
      Client(channel).Smooth({ToTrack(SyntheticCurve(100, 0.01), "late")}, {});
  EXPECT_EQ(late.status().code(), absl::StatusCode::kUnavailable) << late.status();
  call.join();
  EXPECT_TRUE(result.ok()) << result.status();  // the accepted call completed
  if (result.ok()) {
    EXPECT_EQ(result->tracks(0).time_size(), 20000);
  }
  EXPECT_EQ(server.Wait(), 0);
  const std::string log = server.log();
  EXPECT_NE(log.find("stopping"), std::string::npos) << log;
  EXPECT_NE(log.find("Smooth tracks=1 frames=20000"), std::string::npos) << log;
  // And nothing listens any more.
  EXPECT_FALSE(CheckHealth(grpc::CreateChannel(target, grpc::InsecureChannelCredentials()),
                           absl::Milliseconds(500))
                   .ok());
}

// --log_format=json: one object per call, with the request id the client sent, the peer,
// the RPC, frames, status and durations, encoded so any message stays valid JSON.
TEST(ServerProcessTest, JsonLogLinesCarryTheRequestId) {
  ServerProcess server(POSEFAIR_SERVER, {"--log_format=json"});
  ASSERT_GT(server.port(), 0);
  auto stub = v1::MotionSmoother::NewStub(grpc::CreateChannel(
      "127.0.0.1:" + std::to_string(server.port()), grpc::InsecureChannelCredentials()));
  for (const char* id : {"job-17/frame \"a\"", "job-18"}) {
    grpc::ClientContext context;
    context.AddMetadata("x-request-id", id);
    v1::SmoothRequest request;
    *request.add_tracks() = ToTrack(SyntheticCurve(200, 0.01), "t");
    if (std::string(id) == "job-18") request.mutable_options()->set_alpha(-1);
    v1::SmoothResponse response;
    stub->Smooth(&context, request, &response);
  }
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(), 0);
  std::vector<google::protobuf::Struct> lines;
  std::istringstream log(server.log());
  for (std::string line; std::getline(log, line);) {
    if (line.empty() || line[0] != '{') continue;
    google::protobuf::Struct parsed;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(line, &parsed).ok()) << line;
    lines.push_back(parsed);
  }
  ASSERT_EQ(lines.size(), 2u) << server.log();
  // The first id has a space: not a valid id, so the server made one.
  const auto& ok = lines[0].fields();
  EXPECT_EQ(ok.at("rpc").string_value(), "Smooth");
  EXPECT_THAT(ok.at("request_id").string_value(), ::testing::MatchesRegex("[0-9a-f]{16}"));
  EXPECT_THAT(ok.at("peer").string_value(), ::testing::StartsWith("ipv4:127.0.0.1:"));
  EXPECT_EQ(ok.at("code").string_value(), "OK");
  EXPECT_EQ(ok.at("level").string_value(), "info");
  EXPECT_EQ(ok.at("tracks").number_value(), 1);
  EXPECT_EQ(ok.at("frames_in").number_value(), 200);
  EXPECT_EQ(ok.at("frames_out").number_value(), 200);
  EXPECT_GT(ok.at("duration_ms").number_value(), 0);
  EXPECT_GT(ok.at("solve_ms").number_value(), 0);
  EXPECT_THAT(ok.at("time").string_value(), ::testing::MatchesRegex("20[0-9-]{8}T[0-9:.]{12}Z"));
  const auto& bad = lines[1].fields();
  EXPECT_EQ(bad.at("request_id").string_value(), "job-18");
  EXPECT_EQ(bad.at("code").string_value(), "INVALID_ARGUMENT");
  EXPECT_EQ(bad.at("level").string_value(), "warning");
  EXPECT_THAT(bad.at("message").string_value(), ::testing::HasSubstr("alpha"));
  EXPECT_EQ(bad.at("frames_out").number_value(), 0);
}

// Metrics on a port of their own: the exposition over HTTP, and the loopback rule.
TEST(ServerProcessTest, MetricsEndpointAndItsLoopbackRule) {
  ServerProcess server(POSEFAIR_SERVER, {"--metrics_listen=127.0.0.1:0"});
  ASSERT_GT(server.port(), 0);
  EXPECT_THAT(server.log_so_far(), ::testing::HasSubstr("metrics at http://127.0.0.1:"));
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(), 0);
  ServerProcess remote(POSEFAIR_SERVER, {"--metrics_listen=0.0.0.0:0"});
  EXPECT_EQ(remote.port(), 0);  // refused before listening
  EXPECT_EQ(remote.Wait(), 2);
  EXPECT_THAT(remote.log(), ::testing::HasSubstr("--metrics_allow_remote"));
}

// Bytes that are not gRPC on the port: random garbage, and the HTTP/2 preface followed by a
// truncated frame, each on its own connection that then goes away. The server stays up and
// keeps answering.
TEST(ServerProcessTest, GarbageAndTruncatedFramesLeaveTheServerServing) {
  TestServer server;
  ASSERT_GT(server.port(), 0);
  auto send_and_close = [&](const std::string& bytes) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(server.port()));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    EXPECT_EQ(write(fd, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    close(fd);
  };
  std::mt19937 rng(11);
  std::string garbage(64 << 10, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  send_and_close(garbage);
  const std::string preface = "PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
  send_and_close(preface + std::string("\x00\x40\x00\x01", 4));  // a HEADERS frame cut short
  send_and_close(preface + std::string("\x00\x00\x06\x04\x00\x00\x00\x00\x00\x00\x03", 11));
  send_and_close("GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  EXPECT_TRUE(CheckHealth(channel, absl::Seconds(5)).ok());
  EXPECT_TRUE(Client(channel).Smooth({ToTrack(SyntheticCurve(100, 0.01), "t")}, {}).ok());
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(), 0);
}

// SIGTERM while 6 threads call Smooth and 2 live streams send frames: every batch call ends OK
// or with UNAVAILABLE (retryable, nothing half done), or, once the drain has refused it calls,
// CANCELLED from gRPC's shutdown (a call that reached the port after it; no handler saw it:
// grpc/grpc#41785, the client library retries those); every live frame the server read comes
// back before its stream ends; the server exits 0.
TEST(ServerProcessTest, SigtermUnderLoadLosesNothingAccepted) {
  TestServer server;
  ASSERT_GT(server.port(), 0);
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  std::atomic<bool> stop{false}, terminated{false};
  std::atomic<int> ok{0}, unavailable{0}, cancelled_at_shutdown{0}, other{0};
  std::vector<std::thread> threads;
  const std::vector<v1::Track> tracks = {ToTrack(SyntheticCurve(1000, 0.01), "t")};
  // Named cutoffs: short calls (the automatic default is several times slower), so many start
  // while the server drains.
  v1::SmoothingOptions options;
  options.set_position_cutoff_hz(6);
  options.set_orientation_cutoff_hz(6);
  for (int t = 0; t < 6; ++t) {
    threads.emplace_back([&] {
      Client client(channel);
      // This thread's outcomes in order: OK* then UNAVAILABLE or CANCELLED, a CANCELLED only
      // after an UNAVAILABLE (the drain comes first) and never an OK after a CANCELLED.
      bool refused = false, dropped = false;
      while (!stop) {
        const absl::StatusOr<v1::SmoothResponse> r =
            client.Smooth(tracks, options, absl::Seconds(30));
        if (r.ok() && r->tracks(0).time_size() == 1000) {
          ++ok;
          EXPECT_FALSE(dropped) << "a call succeeded after gRPC's shutdown dropped one";
        } else if (r.status().code() == absl::StatusCode::kUnavailable) {
          ++unavailable;
          refused = true;
        } else if (terminated && r.status().code() == absl::StatusCode::kCancelled) {
          ++cancelled_at_shutdown;
          EXPECT_TRUE(refused) << "CANCELLED before the drain refused this thread a call";
          dropped = true;
        } else {
          ++other;
          ADD_FAILURE() << r.status();
        }
        if (!r.ok()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    });
  }
  std::atomic<int> streams_checked{0}, streams_answered{0};
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      auto stub = v1::MotionSmoother::NewStub(channel);
      std::mutex mu;
      int64_t back = 0, last_in = -1, last_out = -1;
      v1::StreamConfig config;
      config.set_lag_seconds(0.05);
      auto stream = LiveStream::Open(*stub, config, [&](const v1::StreamResponse& r) {
        std::lock_guard<std::mutex> lock(mu);
        if (back == 0 && r.frames_size() > 0) ++streams_answered;
        for (const v1::Track& f : r.frames()) back += f.time_size();
        for (const v1::TrackStreamStats& s : r.stats().tracks()) {
          last_in = s.frames_in();
          last_out = s.frames_out();
        }
      });
      ASSERT_TRUE(stream.ok());
      const v1::Track run = ToTrack(SyntheticCurve(100000, 0.001), "live" + std::to_string(t));
      for (int k = 0; k < run.time_size() && !stop; k += 10) {
        v1::StreamRequest request;
        // Frames k .. k+9 only.
        v1::Track part;
        part.set_name(run.name());
        part.mutable_time()->Add(run.time().begin() + k, run.time().begin() + k + 10);
        part.mutable_position()->Add(run.position().begin() + 3 * k, run.position().begin() + 3 * k + 30);
        part.mutable_orientation()->Add(run.orientation().begin() + 4 * k,
                                        run.orientation().begin() + 4 * k + 40);
        *request.add_frames() = std::move(part);
        if (!(*stream)->Send(request)) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      const absl::Status end = (*stream)->Finish();
      EXPECT_TRUE(end.ok() || end.code() == absl::StatusCode::kUnavailable) << end;
      std::lock_guard<std::mutex> lock(mu);
      EXPECT_EQ(back, last_in) << "every frame the server read came back";
      EXPECT_EQ(last_out, last_in);
      EXPECT_GT(back, 0);
      ++streams_checked;
    });
  }
  // The load is on (calls answered, both streams flowing; slow builds such as TSan's take a
  // while), then SIGTERM.
  const auto t0 = std::chrono::steady_clock::now();
  while ((ok == 0 || streams_answered < 2) &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  terminated = true;
  server.Signal(SIGTERM);
  // Load on until calls see the drain (slow builds finish their calls in flight first).
  const auto t1 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  while (unavailable == 0 && std::chrono::steady_clock::now() - t1 < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stop = true;
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(server.Wait(), 0);
  EXPECT_GT(ok, 0);
  EXPECT_GT(unavailable, 0) << "no call saw the drain";
  EXPECT_EQ(other, 0);
  std::printf("ok %d, unavailable %d, cancelled at shutdown %d\n", ok.load(), unavailable.load(),
              cancelled_at_shutdown.load());
  EXPECT_EQ(streams_checked, 2);
}

// A request over --max_message_bytes is refused with RESOURCE_EXHAUSTED, and the server goes on.
TEST(ServerProcessTest, OversizedMessagesAreRefused) {
  ServerProcess server(POSEFAIR_SERVER, {"--max_message_bytes=100000"});
  ASSERT_GT(server.port(), 0);
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  Client client(channel);
  client.set_max_message_bytes(size_t{64} << 20);  // send it whole, no chunking
  const absl::StatusOr<v1::SmoothResponse> big =
      client.Smooth({ToTrack(SyntheticCurve(20000, 0.01), "big")}, {});
  EXPECT_EQ(big.status().code(), absl::StatusCode::kResourceExhausted) << big.status();
  EXPECT_TRUE(client.Smooth({ToTrack(SyntheticCurve(100, 0.01), "small")}, {}).ok());
}

TEST(ServerProcessTest, ReflectionListsTheServices) {
  TestServer server;
  ASSERT_GT(server.port(), 0);
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server.port()),
                                     grpc::InsecureChannelCredentials());
  auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto stream = stub->ServerReflectionInfo(&context);
  grpc::reflection::v1alpha::ServerReflectionRequest request;
  request.set_list_services("");
  ASSERT_TRUE(stream->Write(request));
  // And the contract itself: the file that defines the service.
  request.set_file_containing_symbol("posefair.v1.MotionSmoother");
  ASSERT_TRUE(stream->Write(request));
  stream->WritesDone();
  std::vector<std::string> services;
  bool got_file = false;
  grpc::reflection::v1alpha::ServerReflectionResponse response;
  while (stream->Read(&response)) {
    for (const auto& s : response.list_services_response().service()) services.push_back(s.name());
    if (response.has_file_descriptor_response()) {
      got_file = response.file_descriptor_response().file_descriptor_proto_size() > 0;
    }
  }
  EXPECT_TRUE(stream->Finish().ok());
  EXPECT_THAT(services, ::testing::Contains("posefair.v1.MotionSmoother"));
  EXPECT_THAT(services, ::testing::Contains("grpc.health.v1.Health"));
  EXPECT_TRUE(got_file);
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(), 0);
}

}  // namespace
}  // namespace posefair::testing
