// The server's own health from outside gRPC: a listener that no longer accepts (gRPC 1.51
// stops accepting for good after one EMFILE, grpc/grpc#20418) and a resident size beyond its
// bound. Either makes the process drain and exit non-zero, for its supervisor to restart it.
#ifndef POSEFAIR_SERVER_LISTENER_WATCHDOG_H_
#define POSEFAIR_SERVER_LISTENER_WATCHDOG_H_

#include <sys/resource.h>

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace posefair {

// Raises the soft limit on open files to the hard limit; returns the soft limit in force.
rlim_t RaiseFdLimit();

// The process's resident set size in bytes (0 when /proc cannot tell).
size_t ResidentBytes();

class ListenerWatchdog {
 public:
  struct Options {
    std::string host = "127.0.0.1";  // where to connect to reach the listener
    int port = 0;
    // Checks this often; `failures` checks in a row whose connection was not accepted within
    // accept_seconds mean the acceptor is dead. A check that cannot open a socket (the process
    // is out of descriptors right now) says nothing.
    double period_seconds = 2;
    double accept_seconds = 1;
    int failures = 3;
    // Resident size beyond which the server stops (0: no bound), looked at this often.
    size_t max_resident_bytes = 0;
    double size_period_seconds = 0.05;
  };

  // Starts the thread; `on_failure` runs on it once, with the reason, and the checks stop.
  ListenerWatchdog(Options options, std::function<void(const std::string&)> on_failure);
  ~ListenerWatchdog();  // stops and joins
  ListenerWatchdog(const ListenerWatchdog&) = delete;
  ListenerWatchdog& operator=(const ListenerWatchdog&) = delete;

  // Whether the server took a connection off the listen queue: the kernel's socket for it
  // gets an inode once accepted (/proc/net/tcp).
  static bool Accepted(int server_port, int client_port);

 private:
  // A self-connection waiting to be accepted, or none (fd < 0).
  struct Probe {
    int fd = -1;
    int client_port = 0;
    std::chrono::steady_clock::time_point deadline;
  };

  void Run();
  // The next step of the acceptor check; a reason when the acceptor is dead.
  std::string StepAcceptCheck(std::chrono::steady_clock::time_point now);
  void OpenProbe(std::chrono::steady_clock::time_point now);
  void CloseProbe();

  Probe probe_;
  int not_accepted_ = 0;
  std::chrono::steady_clock::time_point next_probe_;

  const Options options_;
  const std::function<void(const std::string&)> on_failure_;
  std::mutex mu_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_LISTENER_WATCHDOG_H_
