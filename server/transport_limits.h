// The HTTP/2 and memory limits of posefair-server's listener: what bounds a connection's cost
// before any handler runs (floods, idle connections, silent peers). One source of their
// defaults; the flags take theirs from here.
#ifndef POSEFAIR_SERVER_TRANSPORT_LIMITS_H_
#define POSEFAIR_SERVER_TRANSPORT_LIMITS_H_

#include "grpcpp/grpcpp.h"

namespace posefair {

struct TransportLimits {
  // Memory gRPC may use for its buffers (gRPC's ResourceQuota), MB. Reading stops (and
  // connections are refused) at the quota instead of the process growing. 0: no quota.
  int memory_quota_mb = 1024;
  // Streams one HTTP/2 connection may have open (SETTINGS_MAX_CONCURRENT_STREAMS).
  int max_concurrent_streams_per_connection = 100;
  // Largest header list a call may send, bytes (SETTINGS_MAX_HEADER_LIST_SIZE): bounds what a
  // CONTINUATION flood can make the server hold.
  int max_header_list_bytes = 16 * 1024;
  // Keepalive enforcement: pings closer than this without data count as strikes, and
  // max_ping_strikes of them close the connection (ENHANCE_YOUR_CALM).
  int min_ping_interval_seconds = 10;
  int max_ping_strikes = 2;
  // The server pings an idle connection this often and drops it when no answer comes within
  // keepalive_timeout_seconds: dead peers give their connections back.
  int keepalive_seconds = 60;
  int keepalive_timeout_seconds = 20;
  // A connection with no call for this long is closed (GOAWAY). 0: never.
  int max_connection_idle_seconds = 300;
  // A connection is asked to go away after this long, and given the grace period to finish its
  // calls; clients reconnect (and rebalance). 0: never.
  int max_connection_age_seconds = 3600;
  int max_connection_age_grace_seconds = 600;
};

// Sets the limits on `builder` (channel arguments, and `quota`'s memory, which must outlive
// the server).
void ApplyTransportLimits(const TransportLimits& limits, grpc::ResourceQuota& quota,
                          grpc::ServerBuilder& builder);

}  // namespace posefair

#endif  // POSEFAIR_SERVER_TRANSPORT_LIMITS_H_
