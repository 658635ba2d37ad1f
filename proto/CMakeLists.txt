# The wire contract compiled for C++: posefair.v1 messages and service stubs, plus the standard
# grpc.health.v1 messages (from Debian's grpc-proto) for the health client.
find_program(POSEFAIR_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
set(POSEFAIR_HEALTH_PROTO_DIR /usr/share/grpc-proto CACHE PATH "Where grpc/health/v1/health.proto lives")
set(gen ${CMAKE_CURRENT_BINARY_DIR})

function(posefair_grpc_proto out_srcs root rel)
  get_filename_component(stem ${rel} NAME_WE)
  get_filename_component(dir ${rel} DIRECTORY)
  set(outputs ${gen}/${dir}/${stem}.pb.cc ${gen}/${dir}/${stem}.pb.h
              ${gen}/${dir}/${stem}.grpc.pb.cc ${gen}/${dir}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND protobuf::protoc --proto_path=${root} --cpp_out=${gen} --grpc_out=${gen}
            --plugin=protoc-gen-grpc=${POSEFAIR_GRPC_CPP_PLUGIN} ${root}/${rel}
    DEPENDS ${root}/${rel}
    COMMENT "protoc ${rel}")
  set(${out_srcs} ${${out_srcs}} ${gen}/${dir}/${stem}.pb.cc ${gen}/${dir}/${stem}.grpc.pb.cc
      PARENT_SCOPE)
endfunction()

set(srcs)
posefair_grpc_proto(srcs ${CMAKE_CURRENT_SOURCE_DIR} posefair/v1/posefair.proto)
posefair_grpc_proto(srcs ${POSEFAIR_HEALTH_PROTO_DIR} grpc/health/v1/health.proto)
add_library(posefair_proto ${srcs})
target_include_directories(posefair_proto PUBLIC $<BUILD_INTERFACE:${gen}> $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)
target_link_libraries(posefair_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)

# The reflection protocol, for a test that asks a running posefair-server what it serves. Only
# test binaries link it, never together with gRPC::grpc++_reflection (which embeds its own copy).
set(reflection_srcs)
posefair_grpc_proto(reflection_srcs ${POSEFAIR_HEALTH_PROTO_DIR} grpc/reflection/v1alpha/reflection.proto)
add_library(posefair_reflection_proto_for_tests ${reflection_srcs})
target_include_directories(posefair_reflection_proto_for_tests PUBLIC ${gen})
target_link_libraries(posefair_reflection_proto_for_tests PUBLIC gRPC::grpc++ protobuf::libprotobuf)
