# Benchmarks print ratios measured in one run (never timed unit tests).
add_executable(posefair_core_bench core_bench.cc)
target_link_libraries(posefair_core_bench PRIVATE posefair_core posefair_worker_pool)

# The comparison against Ceres Solver on the same objectives, when Ceres is installed
# (scripts/bench.sh installs it; the product and the tests do not need it).
find_package(Ceres QUIET)
if(Ceres_FOUND)
  add_executable(posefair_ceres_bench ceres_bench.cc)
  target_link_libraries(posefair_ceres_bench PRIVATE posefair_core Ceres::ceres)
endif()

add_executable(posefair_service_bench service_bench.cc)
target_link_libraries(posefair_service_bench PRIVATE posefair_service posefair_metrics)

add_executable(posefair_stream_bench stream_bench.cc)
target_link_libraries(posefair_stream_bench PRIVATE posefair_service posefair_client posefair_formats)
target_compile_definitions(posefair_stream_bench PRIVATE POSEFAIR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(posefair_load load_generator.cc)
target_link_libraries(posefair_load PRIVATE posefair_client posefair_core absl::flags
                      absl::flags_parse)
if(POSEFAIR_BUILD_TESTS)
  # A few seconds of the mixed load must end with no error and no lost frame.
  add_test(NAME LoadSmokeTest COMMAND posefair_load --server=$<TARGET_FILE:posefair-server>
           --clients=4 --seconds=3 --chunked_frames=20000)
endif()

# The fidelity comparison (default mode vs oracle cutoff vs Butterworth); its library also
# serves the fast fidelity test.
add_library(posefair_fidelity STATIC fidelity.cc)
target_link_libraries(posefair_fidelity PUBLIC posefair_core posefair_formats)
add_executable(posefair_fidelity_bench fidelity_bench.cc)
target_link_libraries(posefair_fidelity_bench PRIVATE posefair_fidelity posefair_worker_pool)
target_compile_definitions(posefair_fidelity_bench PRIVATE POSEFAIR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Skeletons: world-space fidelity on the CMU take (BVH, GLB) and the CLI's speed on a long BVH.
add_executable(posefair_skeleton_bench skeleton_bench.cc)
target_link_libraries(posefair_skeleton_bench PRIVATE posefair_fidelity posefair_gltf)
target_compile_definitions(posefair_skeleton_bench PRIVATE POSEFAIR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           POSEFAIR_CLI="$<TARGET_FILE:posefair>")
add_dependencies(posefair_skeleton_bench posefair)

# The CLI end to end on long TUM files against the core's solve (the big-files issue).
add_executable(posefair_cli_bench cli_bench.cc)
target_link_libraries(posefair_cli_bench PRIVATE posefair_core posefair_formats)
target_include_directories(posefair_cli_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(posefair_cli_bench PRIVATE POSEFAIR_CLI="$<TARGET_FILE:posefair>"
                           POSEFAIR_SERVER="$<TARGET_FILE:posefair-server>")
add_dependencies(posefair_cli_bench posefair posefair-server)
