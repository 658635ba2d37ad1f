# Benchmarks print ratios measured in one run (never timed unit tests).
add_executable(posefair_core_bench core_bench.cc)
target_link_libraries(posefair_core_bench PRIVATE posefair_core)
