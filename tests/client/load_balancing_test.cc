// Scale-out as a client sees it: one channel to three posefair-server processes shares batch
// calls fairly among them (round_robin), and a server killed or stopped mid-run costs no call.
#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "client/client.h"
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

}  // namespace
}  // namespace posefair::testing
