include(GoogleTest)
add_library(posefair_test_support STATIC support/test_support.cc support/reference_objective.cc)
target_link_libraries(posefair_test_support PUBLIC posefair_core posefair_formats GTest::gtest)
add_subdirectory(core)
