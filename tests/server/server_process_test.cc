// posefair-server as a process: it reports its port, answers health, and on SIGTERM stops
// accepting, lets an in-flight call finish and exits 0.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>

#include "client/client.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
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
