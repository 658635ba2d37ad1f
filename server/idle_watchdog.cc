// The watchdog's loop and its registry.
#include "server/idle_watchdog.h"

namespace posefair {

IdleWatchdog::~IdleWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void IdleWatchdog::Register(Watched* w) {
  std::lock_guard<std::mutex> lock(mu_);
  watched_.insert(w);
  if (!thread_.joinable()) thread_ = std::thread([this] { Run(); });
}

void IdleWatchdog::Unregister(Watched* w) {
  std::lock_guard<std::mutex> lock(mu_);
  watched_.erase(w);
}

void IdleWatchdog::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!wake_.wait_for(lock, period_, [this] { return stop_; })) {
    const auto now = std::chrono::steady_clock::now();
    for (Watched* w : watched_) w->CheckIdle(now);
  }
}

}  // namespace posefair
