// One thread per service that looks at every open live stream a few times per idle period and
// tells the silent ones; replaces a gRPC alarm per stream, whose cancellation at exit raced.
#ifndef POSEFAIR_SERVER_IDLE_WATCHDOG_H_
#define POSEFAIR_SERVER_IDLE_WATCHDOG_H_

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

namespace posefair {

class IdleWatchdog {
 public:
  class Watched {
   public:
    virtual ~Watched() = default;
    // Called on the watchdog's thread, never after Unregister returned.
    virtual void CheckIdle(std::chrono::steady_clock::time_point now) = 0;
  };

  // Checks every watched stream every `period` (a quarter of the idle limit, say). The thread
  // starts with the first Register, so a service without live streams runs none.
  explicit IdleWatchdog(std::chrono::steady_clock::duration period) : period_(period) {}
  ~IdleWatchdog();  // stops and joins the thread
  IdleWatchdog(const IdleWatchdog&) = delete;
  IdleWatchdog& operator=(const IdleWatchdog&) = delete;

  void Register(Watched* w);
  // After this returns, CheckIdle is not running for `w` and will not be called again.
  void Unregister(Watched* w);

 private:
  void Run();

  const std::chrono::steady_clock::duration period_;
  std::mutex mu_;  // guards watched_ and stop_; held while CheckIdle runs
  std::condition_variable wake_;
  std::set<Watched*> watched_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_IDLE_WATCHDOG_H_
