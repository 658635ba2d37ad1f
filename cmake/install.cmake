# cmake --install: the programs, the libraries with their public headers (core's internal/
# headers too, as public ones include them), the proto and generated code, and a package config
# so that another project links posefair::core or posefair::client.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set_target_properties(posefair_numerics PROPERTIES EXPORT_NAME numerics)
set_target_properties(posefair_batch PROPERTIES EXPORT_NAME batch)
set_target_properties(posefair_live PROPERTIES EXPORT_NAME live)
set_target_properties(posefair_core PROPERTIES EXPORT_NAME core)
set_target_properties(posefair_proto PROPERTIES EXPORT_NAME proto)
set_target_properties(posefair_client PROPERTIES EXPORT_NAME client)

install(TARGETS posefair-server posefair RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS posefair_numerics posefair_batch posefair_live posefair_core posefair_proto
                posefair_client
        EXPORT posefairTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/core
        FILES_MATCHING PATTERN "*.h")
install(FILES ${PROJECT_SOURCE_DIR}/client/client.h ${PROJECT_SOURCE_DIR}/client/live_stream.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/client)
install(FILES ${PROJECT_SOURCE_DIR}/proto/posefair/v1/posefair.proto
              ${PROJECT_SOURCE_DIR}/proto/posefair/v1/chunking.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/proto/posefair/v1)
install(DIRECTORY ${PROJECT_BINARY_DIR}/proto/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.pb.h" PATTERN "CMakeFiles" EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/proto/posefair/v1/posefair.proto
        DESTINATION ${CMAKE_INSTALL_DATADIR}/posefair/proto/posefair/v1)

set(POSEFAIR_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/posefair)
install(EXPORT posefairTargets NAMESPACE posefair:: DESTINATION ${POSEFAIR_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/posefairConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/posefairConfig.cmake
                              INSTALL_DESTINATION ${POSEFAIR_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/posefairConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/posefairConfig.cmake
              ${PROJECT_BINARY_DIR}/posefairConfigVersion.cmake
        DESTINATION ${POSEFAIR_CMAKE_DIR})
