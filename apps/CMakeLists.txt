# The jamvib CLI: one file per subcommand, each registering itself (apps/jamvib/command.hpp).
file(GLOB JAMVIB_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jamvib/*.cpp)
add_executable(jamvib_cli ${JAMVIB_CLI_SOURCES})
set_target_properties(jamvib_cli PROPERTIES OUTPUT_NAME jamvib RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
configure_file(${PROJECT_SOURCE_DIR}/cmake/cli_config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/jamvib/cli_config.hpp @ONLY)
target_include_directories(jamvib_cli PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/jamvib)
target_link_libraries(jamvib_cli PRIVATE jamvib CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::HDF5 MPI::MPI_CXX)

# Benchmarks: each apps/bench/*.cpp is one executable jamvib-bench-<name>.
file(GLOB JAMVIB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
foreach(src ${JAMVIB_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(jamvib-bench-${name} ${src})
  set_target_properties(jamvib-bench-${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  target_include_directories(jamvib-bench-${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(jamvib-bench-${name} PRIVATE jamvib CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::HDF5 MPI::MPI_CXX)
endforeach()
