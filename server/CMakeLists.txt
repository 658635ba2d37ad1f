# gRPC adapters: the MotionSmoother service over the core, and the posefair-server binary.
# The bounded pool the service smooths on (std only: the benches run the core on it too).
add_library(posefair_worker_pool worker_pool.cc)
target_include_directories(posefair_worker_pool PUBLIC ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(posefair_worker_pool PUBLIC Threads::Threads)

add_library(posefair_service track_codec.cc motion_smoother_service.cc
            heap_retention.cc stream_session.cc call_support.cc smooth_stream_reactor.cc idle_watchdog.cc
            token_authenticator.cc call_budget.cc chunk_gatherer.cc smooth_chunked_reactor.cc transport_limits.cc listener_watchdog.cc)
target_include_directories(posefair_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posefair_service PUBLIC posefair_core posefair_proto posefair_worker_pool
                      gRPC::grpc++ absl::time)

# Metrics with Debian's prometheus-cpp (pull exposer over civetweb): a kept library instead of a
# hand-written exposition format and HTTP server. Only the server binary links it.
find_package(prometheus-cpp CONFIG REQUIRED)
add_library(posefair_metrics service_metrics.cc)
target_link_libraries(posefair_metrics PUBLIC posefair_service prometheus-cpp::pull)

add_executable(posefair-server server_main.cc)
target_link_libraries(posefair-server PRIVATE posefair_service posefair_metrics gRPC::grpc++_reflection
                      absl::flags absl::flags_parse absl::flags_usage absl::flags_usage_internal absl::strings)
