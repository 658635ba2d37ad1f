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
add_subdirectory(python)
add_subdirectory(blender)
if(POSEFAIR_BUILD_BENCH)
  add_subdirectory(bench)  # tests of the bench programs' shared code
endif()

# The deployment files against the real server (Python 3 with PyYAML; skipped without it).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME DeployManifestsTest
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/manifests_test.py
                   ${PROJECT_SOURCE_DIR} $<TARGET_FILE:posefair-server>)
  set_tests_properties(DeployManifestsTest PROPERTIES SKIP_RETURN_CODE 77)
  # The farm's Indexed Job: its exact command for each index against three servers.
  add_test(NAME BatchJobTest
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/batch_job_test.py
                   ${PROJECT_SOURCE_DIR} $<TARGET_FILE:posefair-server> $<TARGET_FILE:posefair>)
  set_tests_properties(BatchJobTest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# The shipped Prometheus rules and configuration, checked and unit-tested by Debian's promtool
# (package prometheus, installed by the setup); skipped with a message where it is missing.
set(POSEFAIR_PROMTOOL_OR_SKIP
    "command -v promtool >/dev/null || { echo 'promtool is not installed (apt-get install prometheus): skipped'; exit 77; }; promtool")
foreach(check "check rules ${PROJECT_SOURCE_DIR}/docker/prometheus/posefair-rules.yml"
              "check config ${PROJECT_SOURCE_DIR}/docker/prometheus/prometheus.yml"
              "test rules ${CMAKE_CURRENT_SOURCE_DIR}/deploy/posefair-rules.test.yml")
  string(REGEX REPLACE "^([a-z]+) ([a-z]+) .*" "Promtool_\\1_\\2" name "${check}")
  add_test(NAME ${name} COMMAND sh -c "${POSEFAIR_PROMTOOL_OR_SKIP} ${check}")
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
endforeach()

# The container image end to end (docker/test-image.sh: build, health, smooth through the port,
# SIGTERM). About 4 minutes from scratch, seconds when the layers are cached; skipped where
# neither Docker nor root podman with ../shared/tools/container-build.sh is available.
option(POSEFAIR_IMAGE_TEST "Build and test the container image in the test suite" ON)
if(POSEFAIR_IMAGE_TEST)
  add_test(NAME DockerImageTest COMMAND bash ${PROJECT_SOURCE_DIR}/docker/test-image.sh)
  # Alone: its build takes both cores, and the timing tests should not share them.
  set_tests_properties(DockerImageTest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 RUN_SERIAL TRUE
                       ENVIRONMENT "CLI=$<TARGET_FILE:posefair>")
endif()

# The installed library as another project uses it (tests/install/install_test.sh).
add_test(NAME InstallConsumerTest
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR})
set_tests_properties(InstallConsumerTest PROPERTIES TIMEOUT 600)

# posefair-server under abuse as a real process (tests/server/abuse_test.py with the raw HTTP/2
# client h2_abuse.py): idle calls, rapid reset, CONTINUATION flood, fd exhaustion, extreme
# values. Alone, because it measures that good calls still finish within 2 s.
if(Python3_Interpreter_FOUND)
  add_test(NAME AbuseTest
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/server/abuse_test.py
                   ${PROJECT_SOURCE_DIR} $<TARGET_FILE:posefair-server> $<TARGET_FILE:posefair>)
  set_tests_properties(AbuseTest PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)
endif()
