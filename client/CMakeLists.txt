# File formats, the client library and the posefair CLI.
add_library(posefair_formats trajectory_file.cc kitti_pose.cc euler_angles.cc bvh_file.cc file_io.cc
            bvh_skeleton.cc skeleton.cc live_trajectory_input.cc)
target_include_directories(posefair_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posefair_formats PUBLIC absl::statusor absl::strings Eigen3::Eigen)

# glTF 2.0 / GLB through Debian's tinygltf (libtinygltf-dev 2.7, a shared library there).
add_library(posefair_gltf gltf_file.cc)
target_include_directories(posefair_gltf PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posefair_gltf PUBLIC posefair_formats PRIVATE TinyGLTF::TinyGLTF)

# The channels' service config (retries, balancing) is one JSON file, shared with client/python.
set(POSEFAIR_SERVICE_CONFIG_FILE ${PROJECT_SOURCE_DIR}/proto/posefair/v1/service_config.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${POSEFAIR_SERVICE_CONFIG_FILE})
file(READ ${POSEFAIR_SERVICE_CONFIG_FILE} POSEFAIR_SERVICE_CONFIG_JSON)
configure_file(service_config_json.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/client/service_config_json.h @ONLY)

add_library(posefair_client client.cc live_stream.cc)
target_include_directories(posefair_client PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(posefair_client PUBLIC posefair_proto gRPC::grpc++ absl::statusor absl::time
                      absl::strings)

# Before/after plots through gnuplot (a program run at plot time, not a library).
add_library(posefair_plot plot.cc)
target_include_directories(posefair_plot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posefair_plot PUBLIC posefair_core absl::status absl::strings)

# The command-line client; it embeds the service for the default, in-process path.
add_executable(posefair posefair_main.cc cli_support.cc skeleton_command.cc huge_page_heap.cc
               batch_command.cc status_line.cc)
target_link_libraries(posefair PRIVATE posefair_client posefair_formats posefair_gltf posefair_plot
                      posefair_service)
add_subdirectory(python)
