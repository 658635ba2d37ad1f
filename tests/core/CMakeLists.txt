# The core's tests, one folder per library as in core/.
set(POSEFAIR_CORE_TESTS
  numerics/banded_test
  numerics/energy_band_test
  numerics/cutoff_test
  numerics/quaternion_test
  numerics/timeline_test
  batch/adaptive_fairing_test
  batch/chordal_start_test
  batch/cross_validation_test
  batch/default_mode_test
  batch/extreme_values_test
  batch/gaps_test
  batch/orientation_fairing_test
  batch/orientation_objective_test
  batch/pinned_frames_test
  batch/position_fairing_test
  batch/robust_loss_test
  batch/smoother_test
  batch/termination_test
  batch/validation_test
  live/fixed_lag_smoother_test
  live/lag_aware_strength_test
  live/live_strength_test
  live/orientation_recursion_test
  live/position_recursion_test
  live/one_euro_filter_test
)
foreach(path ${POSEFAIR_CORE_TESTS})
  get_filename_component(t ${path} NAME)
  add_executable(${t} ${path}.cc)
  target_link_libraries(${t} PRIVATE posefair_core posefair_test_support GTest::gtest_main GTest::gmock)
  gtest_discover_tests(${t})
endforeach()

# The layering rule (numerics <- batch <- live; server/ and client/ see public headers only;
# core/ no gRPC, protobuf or files), checked on the tree and shown to fail on a tree that
# breaks it.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME LayeringTest
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py
                 ${PROJECT_SOURCE_DIR})
