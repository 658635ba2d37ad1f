include(GoogleTest)
add_library(posefair_test_support STATIC support/test_support.cc support/reference_objective.cc)
target_link_libraries(posefair_test_support PUBLIC posefair_core posefair_formats GTest::gtest)
# Where the tests find data, whatever directory ctest runs them in.
target_compile_definitions(posefair_test_support PRIVATE
  POSEFAIR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_library(posefair_proto_support STATIC support/proto_support.cc)
target_link_libraries(posefair_proto_support PUBLIC posefair_test_support posefair_proto)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(client)
