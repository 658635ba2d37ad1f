# posefair: noise smoothing for rigid-body motion (Hsieh et al. 1997), solved exactly in O(n).
cmake_minimum_required(VERSION 3.25)
project(posefair VERSION 0.2.0 LANGUAGES CXX)

# Debian's Abseil and gRPC are built as C++17; another standard breaks Abseil's ABI.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(POSEFAIR_BUILD_TESTS "Build the GoogleTest suite" ON)
option(POSEFAIR_BUILD_BENCH "Build the benchmarks" ON)
# libFuzzer targets in tests/fuzz (clang only; scripts/fuzz.sh): everything is built with
# coverage instrumentation and ASan + UBSan, the tests and benchmarks are left out.
option(POSEFAIR_FUZZ "Build the libFuzzer targets (clang)" OFF)
set(POSEFAIR_SANITIZE "" CACHE STRING
    "Comma-separated sanitizers, e.g. address,undefined (empty: none)")

if(POSEFAIR_SANITIZE)
  add_compile_options(-fsanitize=${POSEFAIR_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${POSEFAIR_SANITIZE})
endif()
if(POSEFAIR_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  set(POSEFAIR_BUILD_TESTS OFF)
  set(POSEFAIR_BUILD_BENCH OFF)
endif()
add_compile_options(-Wall -Wextra)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(absl REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(TinyGLTF REQUIRED)  # Debian's libtinygltf-dev: glTF / GLB files (client/gltf_file)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)
if(NOT POSEFAIR_FUZZ)
  include(cmake/install.cmake)
endif()

if(POSEFAIR_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(POSEFAIR_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(POSEFAIR_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
