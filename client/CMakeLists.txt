# File formats (and, with the service issue, the client library and CLI).
add_library(posefair_formats tum_format.cc)
target_include_directories(posefair_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posefair_formats PUBLIC absl::statusor absl::strings)

# The main job until the service exists: smooth a bundled real trajectory with the core.
add_executable(posefair_demo demo_main.cc)
target_link_libraries(posefair_demo PRIVATE posefair_core posefair_formats)
