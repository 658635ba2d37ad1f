// The two counters behind CallBudget, under one mutex.
#include "server/call_budget.h"

#include "absl/strings/str_cat.h"

namespace posefair {

std::string CallBudget::Address(const std::string& peer) {
  const size_t colon = peer.rfind(':');
  const size_t scheme = peer.find(':');
  if (colon == std::string::npos || colon == scheme) return peer;  // "unix:/path" and the like
  return peer.substr(0, colon);
}

grpc::Status CallBudget::Acquire(const std::string& peer) {
  const std::string address = Address(peer);
  std::lock_guard<std::mutex> lock(mu_);
  if (max_total_ > 0 && total_ >= max_total_) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        absl::StrCat(total_, " batch calls are in flight; the limit is ",
                                     max_total_, " (--max_concurrent_rpcs)"));
  }
  int& mine = per_peer_[address];
  if (max_per_peer_ > 0 && mine >= max_per_peer_) {
    return grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat(mine, " batch calls from ", address, " are in flight; the limit is ",
                     max_per_peer_, " per address (--max_calls_per_peer)"));
  }
  ++mine;
  ++total_;
  return grpc::Status::OK;
}

void CallBudget::Release(const std::string& peer) {
  const std::string address = Address(peer);
  std::lock_guard<std::mutex> lock(mu_);
  --total_;
  auto it = per_peer_.find(address);
  if (it != per_peer_.end() && --it->second <= 0) per_peer_.erase(it);
}

int CallBudget::total() const {
  std::lock_guard<std::mutex> lock(mu_);
  return total_;
}

}  // namespace posefair
