// How many batch calls (Smooth, SmoothChunked) may be in flight: in total and per peer
// address, so that no one client can hold every slot. Refusals are precise RESOURCE_EXHAUSTED.
#ifndef POSEFAIR_SERVER_CALL_BUDGET_H_
#define POSEFAIR_SERVER_CALL_BUDGET_H_

#include <map>
#include <mutex>
#include <string>

#include "grpcpp/grpcpp.h"

namespace posefair {

// Class invariant: total() == the sum of the per-peer counts, each within its limit.
class CallBudget {
 public:
  // A limit of 0 means none.
  CallBudget(int max_total, int max_per_peer)
      : max_total_(max_total), max_per_peer_(max_per_peer) {}

  // Takes a slot for a call from `peer` (a gRPC peer string, "ipv4:10.0.0.7:51234"; the port
  // is not part of the address) or says which limit is reached.
  grpc::Status Acquire(const std::string& peer);
  // Gives back a slot Acquire gave.
  void Release(const std::string& peer);
  int total() const;

  // "ipv4:10.0.0.7:51234" -> "ipv4:10.0.0.7", "ipv6:[::1]:5" -> "ipv6:[::1]".
  static std::string Address(const std::string& peer);

 private:
  const int max_total_;
  const int max_per_peer_;
  mutable std::mutex mu_;
  int total_ = 0;
  std::map<std::string, int> per_peer_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_CALL_BUDGET_H_
