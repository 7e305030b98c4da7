# libjamvib: one folder per module; each folder's .cpp files are part of the library.
file(GLOB_RECURSE JAMVIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(jamvib SHARED ${JAMVIB_SOURCES})
add_library(jamvib::jamvib ALIAS jamvib)
configure_file(${PROJECT_SOURCE_DIR}/cmake/version_config.hpp.in
               ${PROJECT_BINARY_DIR}/include/jamvib/version_config.hpp @ONLY)
# The commit is read at every build (not only at configure time), so --version and the
# files' creator attribute name the code that was compiled.
add_custom_target(jamvib_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${PROJECT_BINARY_DIR}/lib/git_commit.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/JamvibGitCommit.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/lib/git_commit.hpp)
add_dependencies(jamvib jamvib_git_commit)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/core/version.cpp PROPERTIES
  INCLUDE_DIRECTORIES ${PROJECT_BINARY_DIR}/lib
  COMPILE_DEFINITIONS "JAMVIB_BUILD_TYPE=\"$<IF:$<BOOL:${CMAKE_BUILD_TYPE}>,${CMAKE_BUILD_TYPE},unspecified>\"")
target_include_directories(jamvib
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(jamvib PUBLIC cxx_std_20)
target_compile_options(jamvib PRIVATE -Wall -Wextra -Wno-unused-parameter
  # `#pragma omp simd` reductions in the hot loops (no OpenMP runtime), and sqrt() without
  # errno so that pair loops vectorize (the library never reads errno from libm).
  -fopenmp-simd -fno-math-errno)
# PETSc/SLEPc/HDF5/FFTW/LAPACK stay private: the public headers use only the standard library.
target_link_libraries(jamvib PRIVATE
  PkgConfig::SLEPC PkgConfig::PETSC PkgConfig::HDF5 PkgConfig::FFTW
  Eigen3::Eigen $<BUILD_INTERFACE:jamvib_cholmod> $<BUILD_INTERFACE:jamvib_mumps> LAPACK::LAPACK MPI::MPI_CXX MPI::MPI_C Threads::Threads tomlplusplus::tomlplusplus ${CMAKE_DL_LIBS})
set_target_properties(jamvib PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
# GCC 12 on Debian tunes gathers off (the Gather Data Sampling mitigation); FIRE's pair block
# is faster with them on (docs/design.md, "FIRE").
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/minimize/fire.cpp PROPERTIES COMPILE_OPTIONS "-mtune-ctrl=use_gather")
