set(POSEFAIR_CORE_TESTS
  adaptive_fairing_test
  banded_test
  cross_validation_test
  cutoff_test
  fixed_lag_smoother_test
  gaps_test
  live_strength_test
  one_euro_filter_test
  orientation_fairing_test
  position_fairing_test
  quaternion_test
  robust_loss_test
  smoother_test
  validation_test
)
foreach(t ${POSEFAIR_CORE_TESTS})
  add_executable(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE posefair_core posefair_test_support GTest::gtest_main GTest::gmock)
  gtest_discover_tests(${t})
endforeach()
