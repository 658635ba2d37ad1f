add_executable(motion_smoother_service_test motion_smoother_service_test.cc)
target_link_libraries(motion_smoother_service_test PRIVATE posefair_service posefair_test_support
                      GTest::gtest_main GTest::gmock)
gtest_discover_tests(motion_smoother_service_test)
