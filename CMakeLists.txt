cmake_minimum_required(VERSION 3.25)
project(jamvib VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Vibrations of jammed disk packings")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(JAMVIB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(JAMVIB_BUILD_APPS "Build the jamvib CLI and benchmarks" ON)
option(JAMVIB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(JamvibDependencies)

# Installed binaries find libjamvib relative to themselves, and keep the paths of the
# libraries they were linked with (PETSc, SLEPc, HDF5 outside the default search path).
set(JAMVIB_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/jamvib)
file(RELATIVE_PATH JAMVIB_BIN_TO_LIB /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
file(RELATIVE_PATH JAMVIB_BIN_TO_DATA /${CMAKE_INSTALL_BINDIR} /${JAMVIB_INSTALL_DATADIR})
set(CMAKE_INSTALL_RPATH "$ORIGIN/${JAMVIB_BIN_TO_LIB}")
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH TRUE)

# The interpreter that runs the figure script: the first candidate that imports numpy,
# h5py and matplotlib. JAMVIB_PYTHON in the environment overrides it at run time.
set(JAMVIB_PYTHON "" CACHE FILEPATH "Python interpreter for figures (needs numpy, h5py, matplotlib)")
if(NOT JAMVIB_PYTHON)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  foreach(candidate ${Python3_EXECUTABLE} /usr/bin/python3)
    execute_process(COMMAND ${candidate} -c "import numpy, h5py, matplotlib"
                    RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
    if(rc EQUAL 0)
      set(JAMVIB_PYTHON ${candidate} CACHE FILEPATH "Python interpreter for figures (needs numpy, h5py, matplotlib)" FORCE)
      break()
    endif()
  endforeach()
  if(NOT JAMVIB_PYTHON)
    message(WARNING "no Python with numpy, h5py and matplotlib: `jamvib run` will write results without figures "
                    "unless JAMVIB_PYTHON names one at run time")
  endif()
endif()

if(JAMVIB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# The libFuzzer target tests/fuzz_packing_libfuzzer (clang only): the library is built with
# coverage instrumentation and AddressSanitizer so that the fuzzer sees its branches.
option(JAMVIB_LIBFUZZER "Build the libFuzzer packing-reader target (needs clang)" OFF)
if(JAMVIB_LIBFUZZER)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "JAMVIB_LIBFUZZER needs clang (CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
endif()

add_subdirectory(lib)
if(JAMVIB_BUILD_APPS)
  add_subdirectory(apps)
endif()
include(JamvibPython)
if(JAMVIB_BUILD_PYTHON_MODULE)
  add_subdirectory(apps/python)
endif()
if(JAMVIB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(JamvibInstall)
