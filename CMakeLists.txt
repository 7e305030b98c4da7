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

if(JAMVIB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(lib)
if(JAMVIB_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(JAMVIB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(JamvibInstall)
