// Worker threads over one queue; batches wait on a per-batch counter.
#include "server/worker_pool.h"

#include <atomic>
#include <memory>

namespace posefair {

WorkerPool::WorkerPool(int threads) {
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Work(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  ready_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::Work() {
  while (true) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      ready_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, nothing left
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    job();
  }
}

void WorkerPool::Post(std::function<void()> job) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    queue_.push_back(std::move(job));
  }
  ready_.notify_one();
}

void WorkerPool::RunAll(std::vector<std::function<void()>> jobs) {
  struct Batch {
    std::mutex mu;
    std::condition_variable done;
    size_t remaining;
  };
  auto batch = std::make_shared<Batch>();
  batch->remaining = jobs.size();
  auto finish = [batch] {
    std::lock_guard<std::mutex> lock(batch->mu);
    if (--batch->remaining == 0) batch->done.notify_all();
  };
  // The first job runs here; the rest are offered to the workers, and the caller takes back
  // whatever they have not started, so no batch waits on a busy pool.
  std::vector<std::shared_ptr<std::atomic<bool>>> claimed;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (size_t i = 1; i < jobs.size(); ++i) {
      auto flag = std::make_shared<std::atomic<bool>>(false);
      claimed.push_back(flag);
      queue_.push_back([job = jobs[i], flag, finish] {
        if (!flag->exchange(true)) {
          job();
          finish();
        }
      });
    }
  }
  ready_.notify_all();
  if (!jobs.empty()) {
    jobs[0]();
    finish();
  }
  for (size_t i = 1; i < jobs.size(); ++i) {
    if (!claimed[i - 1]->exchange(true)) {
      jobs[i]();
      finish();
    }
  }
  std::unique_lock<std::mutex> lock(batch->mu);
  batch->done.wait(lock, [&] { return batch->remaining == 0; });
}

size_t WorkerPool::queued() {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

}  // namespace posefair
