# The Python package `posefair` (client/python/posefair) assembled in build/python: its sources,
# the gRPC modules generated from proto/ by Debian's protoc and grpc_python_plugin, the service
# config, and _build.py (the chunking constants read from proto/posefair/v1/chunking.h, the
# built server's path). Off, with a message, where grpc_python_plugin is missing.
find_program(POSEFAIR_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT POSEFAIR_GRPC_PYTHON_PLUGIN)
  message(STATUS "grpc_python_plugin not found (protobuf-compiler-grpc): no Python package")
  return()
endif()
# Debian's interpreter: the one with python3-grpcio, python3-protobuf and python3-numpy (a
# python3 earlier on PATH, such as pyenv's, has none of them).
set(POSEFAIR_PYTHON /usr/bin/python3 CACHE FILEPATH "The Python 3 that runs the package's tests")

set(out ${PROJECT_BINARY_DIR}/python)
set(package ${out}/posefair)
set(proto ${PROJECT_SOURCE_DIR}/proto/posefair/v1/posefair.proto)
set(generated ${package}/v1/posefair_pb2.py ${package}/v1/posefair_pb2_grpc.py)
add_custom_command(
  OUTPUT ${generated}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${package}/v1
  COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${out}
          --grpc_python_out=${out} --plugin=protoc-gen-grpc_python=${POSEFAIR_GRPC_PYTHON_PLUGIN}
          ${proto}
  COMMAND ${CMAKE_COMMAND} -E touch ${package}/v1/__init__.py
  DEPENDS ${proto}
  COMMENT "protoc (Python) posefair/v1/posefair.proto")

file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/posefair/*.py)
set(copied)
foreach(source ${sources} ${PROJECT_SOURCE_DIR}/proto/posefair/v1/service_config.json)
  get_filename_component(file ${source} NAME)
  add_custom_command(OUTPUT ${package}/${file}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${package}/${file}
                     DEPENDS ${source})
  list(APPEND copied ${package}/${file})
endforeach()

set(chunking ${PROJECT_SOURCE_DIR}/proto/posefair/v1/chunking.h)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${chunking})
file(STRINGS ${chunking} frames_line REGEX "kFramesPerChunk = ")
string(REGEX REPLACE ".*= ([0-9']+).*" "\\1" POSEFAIR_FRAMES_PER_CHUNK "${frames_line}")
string(REPLACE "'" "" POSEFAIR_FRAMES_PER_CHUNK "${POSEFAIR_FRAMES_PER_CHUNK}")
file(STRINGS ${chunking} bytes_line REGEX "kMaxUnchunkedRequestBytes = ")
string(REGEX REPLACE ".*= ([0-9]+) << ([0-9]+).*" "\\1 << \\2" POSEFAIR_MAX_UNCHUNKED "${bytes_line}")
if(NOT POSEFAIR_FRAMES_PER_CHUNK MATCHES "^[0-9]+$" OR NOT POSEFAIR_MAX_UNCHUNKED MATCHES "^[0-9]+ << [0-9]+$")
  message(FATAL_ERROR "cannot read the chunking constants from ${chunking}")
endif()
configure_file(_build.py.in ${CMAKE_CURRENT_BINARY_DIR}/_build.py.in @ONLY)
file(GENERATE OUTPUT ${package}/_build.py INPUT ${CMAKE_CURRENT_BINARY_DIR}/_build.py.in)

add_custom_target(posefair_python ALL DEPENDS ${generated} ${copied} posefair-server)

# The Blender add-on as Blender installs it (Preferences > Add-ons > Install...): a zip of
# posefair_blender/ with the package inside it (vendor/posefair), build/posefair_blender.zip.
set(addon_dir ${PROJECT_BINARY_DIR}/blender/posefair_blender)
file(GLOB addon_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/client/blender/posefair_blender/*.py)
set(POSEFAIR_BLENDER_ZIP ${PROJECT_BINARY_DIR}/posefair_blender.zip CACHE INTERNAL "")
add_custom_command(
  OUTPUT ${POSEFAIR_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${addon_dir}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${addon_dir}/vendor
  COMMAND ${CMAKE_COMMAND} -E copy ${addon_sources} ${addon_dir}
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${package} ${addon_dir}/vendor/posefair
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${addon_dir}/vendor/posefair/__pycache__
          ${addon_dir}/vendor/posefair/v1/__pycache__
  COMMAND ${CMAKE_COMMAND} -E chdir ${PROJECT_BINARY_DIR}/blender
          ${CMAKE_COMMAND} -E tar cf ${POSEFAIR_BLENDER_ZIP} --format=zip posefair_blender
  DEPENDS ${addon_sources} ${generated} ${copied} ${package}/_build.py
  COMMENT "Blender add-on posefair_blender.zip")
add_custom_target(posefair_blender_zip ALL DEPENDS ${POSEFAIR_BLENDER_ZIP})

# cmake --install: the package where Debian's python3 finds it under the prefix
# (/usr/local/lib/python3.11/dist-packages for the default prefix), and the add-on's zip.
execute_process(COMMAND ${POSEFAIR_PYTHON} -c "import sys; print('%d.%d' % sys.version_info[:2])"
                OUTPUT_VARIABLE POSEFAIR_PYTHON_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE python_found)
if(python_found EQUAL 0)
  set(POSEFAIR_PYTHON_SITE lib/python${POSEFAIR_PYTHON_VERSION}/dist-packages CACHE STRING
      "Where cmake --install puts the Python package, under the prefix")
  install(DIRECTORY ${package} DESTINATION ${POSEFAIR_PYTHON_SITE}
          PATTERN "__pycache__" EXCLUDE)
endif()
install(FILES ${POSEFAIR_BLENDER_ZIP} DESTINATION share/posefair)
