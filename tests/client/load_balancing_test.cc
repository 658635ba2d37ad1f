// Scale-out as a client sees it: one channel to three posefair-server processes shares batch
// calls fairly among them (round_robin), and a server killed or stopped mid-run costs no call.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "client/client.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/proto_support.h"
#include "tests/support/server_process.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

int CallsIn(const std::string& log) {
  int n = 0;
  for (size_t at = log.find("Smooth tracks="); at != std::string::npos;
       at = log.find("Smooth tracks=", at + 1)) {
    ++n;
  }
  return n;
}

// Three server processes and the target that lists them all.
void StartThree(std::vector<std::unique_ptr<ServerProcess>>& servers, std::string& target) {
  target = "ipv4:";
  for (int i = 0; i < 3; ++i) {
    servers.push_back(std::make_unique<ServerProcess>(POSEFAIR_SERVER));
    ASSERT_GT(servers.back()->port(), 0);
    target += (i > 0 ? "," : "") + servers.back()->address();
  }
}

TEST(LoadBalancingTest, ThreeServersShareTheCallsAndOneDyingLosesNone) {
  std::vector<std::unique_ptr<ServerProcess>> servers;
  std::string target;
  ASSERT_NO_FATAL_FAILURE(StartThree(servers, target));
  Client client(CreateServiceChannel(target));
  const std::vector<v1::Track> tracks = {ToTrack(SyntheticCurve(200, 0.01), "t")};
  // Let the channel connect to all three before counting shares.
  ASSERT_TRUE(client.Smooth(tracks, {}).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  int ok = 0;
  for (int k = 0; k < 150; ++k) ok += client.Smooth(tracks, {}).ok();
  const int a = CallsIn(servers[0]->log_so_far()), b = CallsIn(servers[1]->log_so_far()),
            c = CallsIn(servers[2]->log_so_far());
  EXPECT_EQ(ok, 150);
  // Round robin: a third each (the first call and a reconnect may tilt it by a few).
  for (int n : {a, b, c}) {
    EXPECT_GE(n, 40) << a << " " << b << " " << c;
    EXPECT_LE(n, 62) << a << " " << b << " " << c;
  }

  // Kill one while calls keep coming from 4 threads: every call still succeeds.
  std::atomic<int> succeeded{0}, failed{0};
  std::vector<std::thread> callers;
  for (int t = 0; t < 4; ++t) {
    callers.emplace_back([&] {
      for (int k = 0; k < 38; ++k) {
        const absl::StatusOr<v1::SmoothResponse> r = client.Smooth(tracks, {});
        (r.ok() ? succeeded : failed)++;
        if (!r.ok()) ADD_FAILURE() << r.status();
      }
    });
  }
  while (succeeded < 30) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  servers[1]->Signal(SIGKILL);
  const int before_kill = succeeded;
  for (std::thread& t : callers) t.join();
  EXPECT_LT(before_kill, 100) << "the kill came after the run";
  std::printf("shares %d %d %d; killed after %d of 152 calls\n", a, b, c, before_kill);
  EXPECT_EQ(succeeded, 152);
  EXPECT_EQ(failed, 0);
  EXPECT_EQ(servers[1]->Wait(), 128 + SIGKILL);
}

// A rolling restart: one of three servers gets SIGTERM while 6 threads keep calling, half of
// them through chunked calls. Calls it refuses while draining (UNAVAILABLE) and calls gRPC
// drops at its shutdown before any handler saw them (CANCELLED, grpc/grpc#41785) are sent
// again to the others (by the channel for Smooth, by Client for SmoothChunked): none fails.
TEST(LoadBalancingTest, OneStoppingGracefullyLosesNone) {
  std::vector<std::unique_ptr<ServerProcess>> servers;
  std::string target;
  ASSERT_NO_FATAL_FAILURE(StartThree(servers, target));
  const std::shared_ptr<grpc::Channel> channel = CreateServiceChannel(target);
  Client client(channel), chunking(channel);
  chunking.set_max_message_bytes(1000);  // every call below goes through SmoothChunked
  const std::vector<v1::Track> tracks = {ToTrack(SyntheticCurve(200, 0.01), "t")};
  // Named cutoffs: short calls, so many arrive while the server drains and shuts down.
  v1::SmoothingOptions options;
  options.set_position_cutoff_hz(6);
  options.set_orientation_cutoff_hz(6);
  ASSERT_TRUE(client.Smooth(tracks, options).ok());
  std::atomic<bool> stop{false};
  std::atomic<int> succeeded{0}, failed{0};
  std::vector<std::thread> callers;
  for (int t = 0; t < 6; ++t) {
    callers.emplace_back([&, t] {
      Client& c = t % 2 == 0 ? client : chunking;
      while (!stop) {
        const absl::StatusOr<v1::SmoothResponse> r = c.Smooth(tracks, options);
        (r.ok() ? succeeded : failed)++;
        if (!r.ok()) ADD_FAILURE() << r.status();
      }
    });
  }
  while (succeeded < 100) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  servers[1]->Signal(SIGTERM);
  EXPECT_EQ(servers[1]->Wait(), 0);
  const int at_exit = succeeded;
  while (succeeded < at_exit + 100) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  stop = true;
  for (std::thread& t : callers) t.join();
  EXPECT_EQ(failed, 0);
}

// A loopback port nothing listens on (yet): bound by the kernel's choice, then let go.
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof a;
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &size) == 0) {
    port = ntohs(a.sin_port);
  }
  close(fd);
  return port;
}

// A rolling restart under a live stream: `posefair stream --realtime` runs on server A (the
// only one up when it starts); B comes up, A gets SIGTERM. A's stream ends with UNAVAILABLE
// after every frame it read came back, and the CLI reconnects (to B) from the first frame not
// back: it exits 0 and writes every frame once, at its own timestamp.
TEST(LoadBalancingTest, ALiveStreamMovesToAnotherServerWhenItsServerStops) {
  ServerProcess a(POSEFAIR_SERVER);
  ASSERT_GT(a.port(), 0);
  const int b_port = FreePort();
  ASSERT_GT(b_port, 0);
  const std::string scratch = ::testing::TempDir() + "/posefair_lb_" + std::to_string(getpid());
  const std::string in = scratch + "_in.txt", out = scratch + "_out.txt", err = scratch + "_err.txt";
  {
    std::ofstream file(in);
    // 3 s at 100 Hz with 2 mm / 0.3 degree of noise, and glitches at frames 100 and 250.
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0, 1);
    for (int k = 0; k < 300; ++k) {
      const double t = 0.01 * k;
      const double x = std::sin(t) + 0.002 * noise(rng) + ((k == 100 || k == 250) ? 0.05 : 0);
      const double y = 0.5 + 0.002 * noise(rng), z = 1 + 0.002 * noise(rng);
      const double a = t + 0.005 * noise(rng);
      file << 50 + t << " " << x << " " << y << " " << z << " 0 0 " << std::sin(a / 2) << " "
           << std::cos(a / 2) << "\n";
    }
  }
  const std::string target = "ipv4:" + a.address() + ",127.0.0.1:" + std::to_string(b_port);
  int exit_code = -1;
  std::thread cli([&] {
    const std::string command = std::string(POSEFAIR_CLI) + " stream " + in + " -o " + out +
                                " --realtime --server " + target + " 2>" + err;
    exit_code = WEXITSTATUS(std::system(command.c_str()));
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ServerProcess b(POSEFAIR_SERVER, {"--listen=127.0.0.1:" + std::to_string(b_port)});
  ASSERT_EQ(b.port(), b_port);
  // The channel retries a refused address with backoff (1 s, then more): give it time to see B.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  a.Signal(SIGTERM);
  EXPECT_EQ(a.Wait(), 0);
  cli.join();
  std::stringstream cli_err;
  cli_err << std::ifstream(err).rdbuf();
  ASSERT_EQ(exit_code, 0) << cli_err.str();
  EXPECT_NE(cli_err.str().find("reconnecting"), std::string::npos) << cli_err.str();
  // The glitches are named as file frames across the reconnect, each once: frame 250 came to B
  // as its stream's frame ~70.
  const std::string summary = cli_err.str();
  const size_t listed = summary.find("rejected as glitches: frames ");
  ASSERT_NE(listed, std::string::npos) << summary;
  std::istringstream frames(summary.substr(listed + 29, summary.find('\n', listed) - listed - 29));
  std::vector<std::string> named{std::istream_iterator<std::string>(frames), {}};
  const bool cut = !named.empty() && named.back() == "...";
  if (cut) named.pop_back();
  EXPECT_EQ(std::set<std::string>(named.begin(), named.end()).size(), named.size()) << summary;
  EXPECT_THAT(named, ::testing::Contains("100")) << summary;
  if (!cut) {
    EXPECT_THAT(named, ::testing::Contains("250")) << summary;
  }
  EXPECT_NE(a.log().find("SmoothStream"), std::string::npos) << "the stream started on A";
  // B logs a call as it ends, just after the client has its status.
  const auto t0 = std::chrono::steady_clock::now();
  while (b.log_so_far().find("SmoothStream") == std::string::npos &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_NE(b.log_so_far().find("SmoothStream"), std::string::npos) << "and went on on B";
  const Curve got = LoadTum(out);
  ASSERT_EQ(got.frames(), 300u);
  for (size_t k = 0; k < got.frames(); ++k) EXPECT_NEAR(got.time[k], 50 + 0.01 * k, 1e-9);
}

}  // namespace
}  // namespace posefair::testing
