# The Python module `jamvib` (apps/python): pybind11 and the headers of the interpreter it is
# built for. JAMVIB_PYTHON_MODULE: AUTO (default) builds it when both are found, ON requires
# them, OFF skips it.
set(JAMVIB_PYTHON_MODULE AUTO CACHE STRING "Build the Python module: AUTO (when pybind11 and Python headers are found), ON or OFF")
set_property(CACHE JAMVIB_PYTHON_MODULE PROPERTY STRINGS AUTO ON OFF)
set(JAMVIB_PYTHON_MODULE_INTERPRETER /usr/bin/python3 CACHE FILEPATH
    "Python interpreter the module is built for and tested with (needs numpy and scipy)")
set(JAMVIB_BUILD_PYTHON_MODULE OFF)
# A sanitized extension cannot be loaded by an interpreter that was not started with the
# sanitizer runtime, so AUTO leaves the module out of sanitizer and fuzzer builds.
if(JAMVIB_PYTHON_MODULE STREQUAL "AUTO" AND (JAMVIB_SANITIZE OR JAMVIB_LIBFUZZER))
  message(STATUS "Python module: not built in a sanitizer or fuzzer build (JAMVIB_PYTHON_MODULE=ON builds it)")
elseif(NOT JAMVIB_PYTHON_MODULE STREQUAL "OFF")
  set(Python_EXECUTABLE ${JAMVIB_PYTHON_MODULE_INTERPRETER})
  find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python_Development.Module_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)
  endif()
  if(Python_Development.Module_FOUND AND pybind11_FOUND)
    set(JAMVIB_BUILD_PYTHON_MODULE ON)
    message(STATUS "Python module: building jamvib for ${Python_EXECUTABLE} (Python ${Python_VERSION}, pybind11 ${pybind11_VERSION})")
  else()
    if(NOT Python_Development.Module_FOUND)
      set(why "no Python headers for ${JAMVIB_PYTHON_MODULE_INTERPRETER} (Debian: python3-dev)")
    else()
      set(why "no pybind11 (Debian: python3-pybind11 pybind11-dev)")
    endif()
    if(JAMVIB_PYTHON_MODULE STREQUAL "ON")
      message(FATAL_ERROR "JAMVIB_PYTHON_MODULE=ON but ${why}")
    endif()
    message(STATUS "Python module: not built, ${why}; set JAMVIB_PYTHON_MODULE_INTERPRETER to another interpreter or JAMVIB_PYTHON_MODULE=OFF")
  endif()
endif()
