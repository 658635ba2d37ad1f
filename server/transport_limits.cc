// TransportLimits as gRPC channel arguments.
#include "server/transport_limits.h"

#include <cstddef>

namespace posefair {
namespace {

int Ms(int seconds) { return seconds > 0 ? seconds * 1000 : -1; }

}  // namespace

void ApplyTransportLimits(const TransportLimits& l, grpc::ResourceQuota& quota,
                          grpc::ServerBuilder& builder) {
  if (l.memory_quota_mb > 0) quota.Resize(static_cast<size_t>(l.memory_quota_mb) << 20);
  builder.SetResourceQuota(quota);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS,
                             l.max_concurrent_streams_per_connection);
  builder.AddChannelArgument(GRPC_ARG_MAX_METADATA_SIZE, l.max_header_list_bytes);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
                             Ms(l.min_ping_interval_seconds));
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, l.max_ping_strikes);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, Ms(l.keepalive_seconds));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, Ms(l.keepalive_timeout_seconds));
  if (l.max_connection_idle_seconds > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, Ms(l.max_connection_idle_seconds));
  }
  if (l.max_connection_age_seconds > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, Ms(l.max_connection_age_seconds));
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                               Ms(l.max_connection_age_grace_seconds));
  }
}

}  // namespace posefair
