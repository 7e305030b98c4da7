# Installs headers, the shared library and a relocatable CMake package so that an
# outside project can do find_package(jamvib) and link jamvib::jamvib.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(TARGETS jamvib EXPORT jamvibTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/jamvib DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/jamvib/version_config.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/jamvib)
if(TARGET jamvib_cli)
  install(TARGETS jamvib_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

set(JAMVIB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/jamvib)
install(EXPORT jamvibTargets NAMESPACE jamvib:: DESTINATION ${JAMVIB_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/jamvibConfig.cmake.in
  ${PROJECT_BINARY_DIR}/jamvibConfig.cmake INSTALL_DESTINATION ${JAMVIB_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/jamvibConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/jamvibConfig.cmake ${PROJECT_BINARY_DIR}/jamvibConfigVersion.cmake
        DESTINATION ${JAMVIB_CMAKE_DIR})
