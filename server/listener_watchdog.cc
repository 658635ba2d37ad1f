// Self-connections and /proc: whether the listener still accepts, and how large the process is.
#include "server/listener_watchdog.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace posefair {
namespace {

// The inode of the server-side socket of a connection to `server_port` from `client_port`, as
// /proc/net/tcp{,6} lists it: 0 while it waits in the listen queue, -1 when not listed.
long ServerSideInode(int server_port, int client_port) {
  for (const char* path : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string sl, local, remote, state, queues, timer, retransmits, uid, timeout;
      long inode = -1;
      fields >> sl >> local >> remote >> state >> queues >> timer >> retransmits >> uid >>
          timeout >> inode;
      const size_t lc = local.rfind(':'), rc = remote.rfind(':');
      if (lc == std::string::npos || rc == std::string::npos) continue;
      if (std::stoi(local.substr(lc + 1), nullptr, 16) == server_port &&
          std::stoi(remote.substr(rc + 1), nullptr, 16) == client_port) {
        return inode;
      }
    }
  }
  return -1;
}

}  // namespace

rlim_t RaiseFdLimit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return 0;
  if (limit.rlim_cur < limit.rlim_max) {
    rlimit raised = limit;
    raised.rlim_cur = limit.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) return raised.rlim_cur;
  }
  return limit.rlim_cur;
}

size_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  size_t pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return 0;
  return pages_resident * static_cast<size_t>(sysconf(_SC_PAGESIZE));
}

ListenerWatchdog::ListenerWatchdog(Options options,
                                   std::function<void(const std::string&)> on_failure)
    : options_(std::move(options)), on_failure_(std::move(on_failure)) {
  thread_ = std::thread([this] { Run(); });
}

ListenerWatchdog::~ListenerWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

bool ListenerWatchdog::Accepted(int server_port, int client_port) {
  return ServerSideInode(server_port, client_port) > 0;
}

void ListenerWatchdog::OpenProbe(std::chrono::steady_clock::time_point now) {
  next_probe_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                          std::chrono::duration<double>(options_.period_seconds));
  // Non-blocking: a full listen queue must not stall the size checks.
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return;  // out of descriptors right now: this check says nothing
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(options_.port));
  inet_pton(AF_INET, options_.host.c_str(), &to.sin_addr);
  sockaddr_in me{};
  socklen_t len = sizeof(me);
  const bool started =
      connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) == 0 || errno == EINPROGRESS;
  if (!started || getsockname(fd, reinterpret_cast<sockaddr*>(&me), &len) != 0) {
    close(fd);
    ++not_accepted_;  // the listener refused outright
    return;
  }
  probe_.fd = fd;
  probe_.client_port = ntohs(me.sin_port);
  probe_.deadline = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(options_.accept_seconds));
}

void ListenerWatchdog::CloseProbe() {
  close(probe_.fd);
  probe_ = Probe();
}

std::string ListenerWatchdog::StepAcceptCheck(std::chrono::steady_clock::time_point now) {
  if (probe_.fd >= 0) {
    if (Accepted(options_.port, probe_.client_port)) {
      not_accepted_ = 0;
      CloseProbe();
    } else if (now >= probe_.deadline) {
      ++not_accepted_;
      CloseProbe();
    }
  } else if (now >= next_probe_) {
    OpenProbe(now);
  }
  if (not_accepted_ < options_.failures) return "";
  return absl::StrCat("the listener on port ", options_.port, " accepted none of ", not_accepted_,
                      " connections in a row (out of file descriptors once? gRPC then stops "
                      "accepting)");
}

void ListenerWatchdog::Run() {
  const auto tick = std::chrono::duration<double>(
      std::min(options_.size_period_seconds, options_.period_seconds));
  next_probe_ = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mu_);
  while (!wake_.wait_for(lock, tick, [this] { return stop_; })) {
    lock.unlock();
    std::string failure;
    const size_t resident = ResidentBytes();
    if (options_.max_resident_bytes > 0 && resident > options_.max_resident_bytes) {
      failure = absl::StrCat("resident size ", resident >> 20, " MB is beyond --max_rss_mb ",
                             options_.max_resident_bytes >> 20);
    } else if (options_.port > 0) {
      failure = StepAcceptCheck(std::chrono::steady_clock::now());
    }
    if (!failure.empty()) {
      if (probe_.fd >= 0) CloseProbe();
      on_failure_(failure);
      return;
    }
    lock.lock();
  }
  if (probe_.fd >= 0) CloseProbe();
}

}  // namespace posefair
