add_executable(motion_smoother_service_test motion_smoother_service_test.cc)
target_link_libraries(motion_smoother_service_test PRIVATE posefair_service posefair_client posefair_proto_support
                      GTest::gtest_main GTest::gmock)
gtest_discover_tests(motion_smoother_service_test)

add_executable(service_metrics_test service_metrics_test.cc)
target_link_libraries(service_metrics_test PRIVATE posefair_metrics posefair_client
                      posefair_proto_support GTest::gtest_main GTest::gmock)
gtest_discover_tests(service_metrics_test)

add_executable(server_process_test server_process_test.cc)
target_link_libraries(server_process_test PRIVATE posefair_client posefair_proto_support
                      posefair_reflection_proto_for_tests GTest::gtest_main GTest::gmock)
target_compile_definitions(server_process_test PRIVATE
  POSEFAIR_SERVER="$<TARGET_FILE:posefair-server>" POSEFAIR_CLI="$<TARGET_FILE:posefair>")
add_dependencies(server_process_test posefair-server posefair)
gtest_discover_tests(server_process_test)

add_executable(smooth_stream_test smooth_stream_test.cc)
target_link_libraries(smooth_stream_test PRIVATE posefair_service posefair_client
                      posefair_proto_support GTest::gtest_main GTest::gmock)
gtest_discover_tests(smooth_stream_test)

add_executable(security_test security_test.cc)
target_link_libraries(security_test PRIVATE posefair_client posefair_proto_support
                      GTest::gtest_main GTest::gmock)
target_compile_definitions(security_test PRIVATE
  POSEFAIR_SERVER="$<TARGET_FILE:posefair-server>" POSEFAIR_CLI="$<TARGET_FILE:posefair>")
add_dependencies(security_test posefair-server posefair)
gtest_discover_tests(security_test)

# The metrics as a real Prometheus (Debian's prometheus package) scrapes them; skipped (77)
# where the binary is missing.
add_test(NAME PrometheusTest
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_test.py
                 $<TARGET_FILE:posefair-server> $<TARGET_FILE:posefair>
                 ${PROJECT_SOURCE_DIR}/data/freiburg1_xyz-groundtruth.txt)
set_tests_properties(PrometheusTest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

add_executable(track_codec_test track_codec_test.cc)
target_link_libraries(track_codec_test PRIVATE posefair_service GTest::gtest_main GTest::gmock)
gtest_discover_tests(track_codec_test)
