# The Python package jamvib: the pybind11 extension _jamvib next to the pure-Python
# src/jamvib/__init__.py (under src/ so that the example beside it does not import the
# sources), laid out in the build tree as it is installed, so that PYTHONPATH=BUILD/python
# imports the same package as PYTHONPATH=PREFIX/lib/python3/dist-packages.
set(JAMVIB_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/jamvib)
# Debian's layout for Python packages outside /usr, whatever the multiarch library dir.
set(JAMVIB_PYTHON_INSTALL_DIR lib/python3/dist-packages/jamvib)
pybind11_add_module(jamvib_python MODULE module.cpp)
set_target_properties(jamvib_python PROPERTIES OUTPUT_NAME _jamvib LIBRARY_OUTPUT_DIRECTORY ${JAMVIB_PYTHON_PACKAGE_DIR})
target_link_libraries(jamvib_python PRIVATE jamvib)
target_compile_options(jamvib_python PRIVATE -Wall -Wextra -Wno-unused-parameter)
# Installed, the extension finds libjamvib relative to itself.
file(RELATIVE_PATH JAMVIB_PYTHON_TO_LIB /${JAMVIB_PYTHON_INSTALL_DIR} /${CMAKE_INSTALL_LIBDIR})
set_target_properties(jamvib_python PROPERTIES INSTALL_RPATH "$ORIGIN/${JAMVIB_PYTHON_TO_LIB}")

set(JAMVIB_PYTHON_SOURCES jamvib/__init__.py)
foreach(f ${JAMVIB_PYTHON_SOURCES})
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/${f} ${PROJECT_BINARY_DIR}/python/${f} COPYONLY)
endforeach()
install(TARGETS jamvib_python LIBRARY DESTINATION ${JAMVIB_PYTHON_INSTALL_DIR})
list(TRANSFORM JAMVIB_PYTHON_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/src/)
install(FILES ${JAMVIB_PYTHON_SOURCES} DESTINATION ${JAMVIB_PYTHON_INSTALL_DIR})
