// A fixed set of worker threads that runs batches of independent jobs: the bounded pool on
// which the tracks of a request are smoothed in parallel, shared by all calls.
#ifndef POSEFAIR_SERVER_WORKER_POOL_H_
#define POSEFAIR_SERVER_WORKER_POOL_H_

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace posefair {

class WorkerPool {
 public:
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Runs every job, on the pool's threads and the caller's, and returns when all are done.
  // The caller works too, so a batch finishes even when every worker is busy with others.
  void RunAll(std::vector<std::function<void()>> jobs);
  // Queues one job for the pool's threads and returns at once (the batch calls of the callback
  // API run their solves so, off gRPC's threads). Needs threads >= 1. The destructor runs what
  // is queued, then joins.
  void Post(std::function<void()> job);
  // Jobs queued and not yet taken by a thread (saturation: a growing queue means the calls
  // outrun the threads).
  size_t queued();

 private:
  void Work();

  std::mutex mu_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> queue_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_WORKER_POOL_H_
