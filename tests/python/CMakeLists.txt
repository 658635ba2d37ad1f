# The Python package against a real posefair-server, with Debian's python3 (client_test.py),
# the C++ client on request files as its reference (cpp_client_roundtrip), and the examples
# (examples_test.py).
add_executable(cpp_client_roundtrip cpp_client_roundtrip.cc)
target_link_libraries(cpp_client_roundtrip PRIVATE posefair_client absl::flags absl::flags_parse)

if(TARGET posefair_python)
  foreach(name Client Examples)
    string(TOLOWER ${name} file)
    add_test(NAME Python${name}Test COMMAND ${POSEFAIR_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/${file}_test.py)
    set_tests_properties(Python${name}Test PROPERTIES TIMEOUT 600 ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python;POSEFAIR_SERVER=$<TARGET_FILE:posefair-server>;POSEFAIR_CPP_ROUNDTRIP=$<TARGET_FILE:cpp_client_roundtrip>")
  endforeach()
endif()
