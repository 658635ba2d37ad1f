# The Python package against a real posefair-server, with Debian's python3 (client_test.py),
# and the C++ client on request files as its reference (cpp_client_roundtrip).
add_executable(cpp_client_roundtrip cpp_client_roundtrip.cc)
target_link_libraries(cpp_client_roundtrip PRIVATE posefair_client absl::flags absl::flags_parse)

if(TARGET posefair_python)
  add_test(NAME PythonClientTest
           COMMAND ${POSEFAIR_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/client_test.py)
  set_tests_properties(PythonClientTest PROPERTIES TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;POSEFAIR_SERVER=$<TARGET_FILE:posefair-server>;POSEFAIR_CPP_ROUNDTRIP=$<TARGET_FILE:cpp_client_roundtrip>")
endif()

if(TARGET posefair_python)
  add_test(NAME PythonExamplesTest
           COMMAND ${POSEFAIR_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.py)
  set_tests_properties(PythonExamplesTest PROPERTIES TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;POSEFAIR_SERVER=$<TARGET_FILE:posefair-server>")
endif()
