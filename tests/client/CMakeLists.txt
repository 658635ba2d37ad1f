add_executable(cli_test cli_test.cc)
target_link_libraries(cli_test PRIVATE posefair_test_support GTest::gtest_main GTest::gmock)
target_compile_definitions(cli_test PRIVATE POSEFAIR_CLI="$<TARGET_FILE:posefair>")
add_dependencies(cli_test posefair)
gtest_discover_tests(cli_test)

add_executable(client_test client_test.cc)
target_link_libraries(client_test PRIVATE posefair_client posefair_service posefair_proto_support
                      GTest::gtest_main)
gtest_discover_tests(client_test)

add_executable(trajectory_file_test trajectory_file_test.cc)
target_link_libraries(trajectory_file_test PRIVATE posefair_formats posefair_test_support
                      GTest::gtest_main GTest::gmock)
gtest_discover_tests(trajectory_file_test)

add_executable(kitti_pose_test kitti_pose_test.cc)
target_link_libraries(kitti_pose_test PRIVATE posefair_formats posefair_test_support
                      GTest::gtest_main GTest::gmock)
gtest_discover_tests(kitti_pose_test)

add_executable(load_balancing_test load_balancing_test.cc)
target_link_libraries(load_balancing_test PRIVATE posefair_client posefair_proto_support
                      posefair_test_support GTest::gmock GTest::gtest_main)
target_compile_definitions(load_balancing_test PRIVATE POSEFAIR_SERVER="$<TARGET_FILE:posefair-server>"
                           POSEFAIR_CLI="$<TARGET_FILE:posefair>")
add_dependencies(load_balancing_test posefair-server posefair)
gtest_discover_tests(load_balancing_test)

add_executable(plot_test plot_test.cc)
target_link_libraries(plot_test PRIVATE posefair_plot posefair_test_support GTest::gtest_main
                      GTest::gmock)
gtest_discover_tests(plot_test)

foreach(t euler_angles_test bvh_file_test)
  add_executable(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE posefair_formats posefair_test_support GTest::gtest_main
                        GTest::gmock)
  gtest_discover_tests(${t})
endforeach()

add_executable(gltf_file_test gltf_file_test.cc)
target_link_libraries(gltf_file_test PRIVATE posefair_gltf posefair_test_support TinyGLTF::TinyGLTF
                      GTest::gtest_main GTest::gmock)
gtest_discover_tests(gltf_file_test)

add_executable(skeleton_cli_test skeleton_cli_test.cc)
target_link_libraries(skeleton_cli_test PRIVATE posefair_formats posefair_gltf posefair_test_support
                      GTest::gtest_main GTest::gmock)
target_compile_definitions(skeleton_cli_test PRIVATE POSEFAIR_CLI="$<TARGET_FILE:posefair>"
                           POSEFAIR_SERVER="$<TARGET_FILE:posefair-server>")
add_dependencies(skeleton_cli_test posefair posefair-server)
gtest_discover_tests(skeleton_cli_test)

add_executable(batch_cli_test batch_cli_test.cc)
target_link_libraries(batch_cli_test PRIVATE posefair_test_support GTest::gtest_main GTest::gmock)
target_compile_definitions(batch_cli_test PRIVATE POSEFAIR_CLI="$<TARGET_FILE:posefair>"
                           POSEFAIR_SERVER="$<TARGET_FILE:posefair-server>")
add_dependencies(batch_cli_test posefair posefair-server)
gtest_discover_tests(batch_cli_test)

# The progress display on a terminal: the CLI under a pseudo-terminal (Python's pty).
add_test(NAME BatchProgressTtyTest
         COMMAND ${POSEFAIR_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/batch_progress_tty_test.py
                 $<TARGET_FILE:posefair> ${PROJECT_SOURCE_DIR})
set_tests_properties(BatchProgressTtyTest PROPERTIES TIMEOUT 300)

# `stream` on a pipe written as a tracker captures (Python's subprocess and threads).
add_test(NAME StreamLiveTest
         COMMAND ${POSEFAIR_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/stream_live_test.py
                 $<TARGET_FILE:posefair> ${PROJECT_SOURCE_DIR} $<TARGET_FILE:posefair-server>)
set_tests_properties(StreamLiveTest PROPERTIES TIMEOUT 300)

add_executable(live_trajectory_input_test live_trajectory_input_test.cc)
target_link_libraries(live_trajectory_input_test PRIVATE posefair_formats GTest::gtest_main
                      GTest::gmock)
gtest_discover_tests(live_trajectory_input_test)
