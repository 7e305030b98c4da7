# Installs headers, the shared library, the CLI with what it reads at run time, and a
# relocatable CMake package so that an outside project can do find_package(jamvib).
#
# Installed tree (PREFIX = CMAKE_INSTALL_PREFIX):
#   bin/jamvib                         finds lib/ through its RPATH ($ORIGIN-relative)
#   lib/libjamvib.so*, lib/cmake/jamvib/
#   include/jamvib/
#   share/jamvib/{README.md,scenes/,packings/,plot/}   data/ of the source tree + the plot script
#   lib/python3/dist-packages/jamvib/  the Python module, when built (apps/python/CMakeLists.txt)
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
  # The scenes name their packings by relative paths (../packings/...), so data/ keeps its shape.
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/scenes ${PROJECT_SOURCE_DIR}/data/packings
          DESTINATION ${JAMVIB_INSTALL_DATADIR})
  install(FILES ${PROJECT_SOURCE_DIR}/data/README.md DESTINATION ${JAMVIB_INSTALL_DATADIR})
  install(FILES ${PROJECT_SOURCE_DIR}/apps/plot/jamvib_plot.py DESTINATION ${JAMVIB_INSTALL_DATADIR}/plot)
endif()

set(JAMVIB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/jamvib)
install(EXPORT jamvibTargets NAMESPACE jamvib:: DESTINATION ${JAMVIB_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/jamvibConfig.cmake.in
  ${PROJECT_BINARY_DIR}/jamvibConfig.cmake INSTALL_DESTINATION ${JAMVIB_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/jamvibConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/jamvibConfig.cmake ${PROJECT_BINARY_DIR}/jamvibConfigVersion.cmake
        DESTINATION ${JAMVIB_CMAKE_DIR})
