find_package(GTest REQUIRED)
include(GoogleTest)
# One GoogleTest executable per folder under tests/unit (mirroring lib/) and tests/hard.
file(GLOB JAMVIB_UNIT_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/unit/*)
foreach(dir ${JAMVIB_UNIT_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
    if(srcs)
      add_executable(test_${module} ${srcs})
      target_include_directories(test_${module} PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR})
      target_link_libraries(test_${module} PRIVATE jamvib GTest::gtest_main PkgConfig::HDF5 MPI::MPI_CXX Eigen3::Eigen)
      # The spectrum tests drive internal operators on PETSc matrices built by hand.
      if(module STREQUAL "spectrum")
        target_link_libraries(test_${module} PRIVATE PkgConfig::SLEPC PkgConfig::PETSC)
      endif()
      gtest_discover_tests(test_${module} PROPERTIES LABELS "unit;${module}" DISCOVERY_TIMEOUT 60)
    endif()
  endif()
endforeach()

# The installed package works for an outside project (find_package + jamvib::jamvib).
add_test(NAME consumer_find_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer-test -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(consumer_find_package PROPERTIES LABELS "consumer" TIMEOUT 300)
# The umbrella header includes every public header (the consumer above uses one declaration of each).
add_test(NAME umbrella_header_complete
         COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/umbrella.cmake)
set_tests_properties(umbrella_header_complete PROPERTIES LABELS "consumer" TIMEOUT 60)

# MPI tests: one executable per folder under tests/mpi/<module>, each run on 1 and on
# 2 ranks (results must not depend on the number of ranks).
find_program(MPIEXEC_PROGRAM NAMES mpirun mpiexec REQUIRED)
file(GLOB JAMVIB_MPI_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/mpi/*)
foreach(dir ${JAMVIB_MPI_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
    if(srcs)
      add_executable(test_mpi_${module} ${srcs} ${CMAKE_CURRENT_SOURCE_DIR}/support/mpi_gtest_main.cpp)
      target_include_directories(test_mpi_${module} PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR})
      target_link_libraries(test_mpi_${module} PRIVATE jamvib GTest::gtest PkgConfig::HDF5 MPI::MPI_CXX Eigen3::Eigen)
      target_compile_definitions(test_mpi_${module} PRIVATE JAMVIB_FUZZ_CORPUS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus")
      # The linalg tests build PETSc matrices by hand for the internal factorizations; the
      # hessian tests compare assembled ones.
      if(module STREQUAL "linalg" OR module STREQUAL "hessian")
        target_link_libraries(test_mpi_${module} PRIVATE PkgConfig::SLEPC PkgConfig::PETSC)
      endif()
      # The placement of slabs also on 3 ranks: strips shared by more than two ranks.
      set(rank_counts 1 2)
      if(module STREQUAL "hessian")
        list(APPEND rank_counts 3)
      endif()
      foreach(np ${rank_counts})
        add_test(NAME mpi_${module}_np${np}
                 COMMAND ${MPIEXEC_PROGRAM} -n ${np} --oversubscribe $<TARGET_FILE:test_mpi_${module}>)
        set_tests_properties(mpi_${module}_np${np} PROPERTIES LABELS "mpi;${module}" PROCESSORS ${np} TIMEOUT 300
          ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_btl_vader_single_copy_mechanism=none")
      endforeach()
    endif()
  endif()
endforeach()

# Hard numerical cases (issue 5): tests/hard/*.cpp, label "hard".
file(GLOB JAMVIB_HARD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hard/*.cpp)
if(JAMVIB_HARD_SOURCES)
  add_executable(test_hard ${JAMVIB_HARD_SOURCES})
  target_include_directories(test_hard PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_hard PRIVATE jamvib GTest::gtest_main PkgConfig::HDF5 MPI::MPI_CXX)
  gtest_discover_tests(test_hard PROPERTIES LABELS "hard" DISCOVERY_TIMEOUT 60)
endif()

# CLI tests: tests/cli/*.sh, each run with the jamvib executable as $1, label "cli".
file(GLOB JAMVIB_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
list(FILTER JAMVIB_CLI_TESTS EXCLUDE REGEX "/lib\\.sh$")  # shared helpers, sourced by the tests
foreach(script ${JAMVIB_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli_${name} COMMAND bash ${script} $<TARGET_FILE:jamvib_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli_${name} PROPERTIES LABELS "cli" TIMEOUT 300
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()
# The quick accuracy benchmark decides its Pareto fronts by wall time (20 % margins); another
# test on the second core skews such timings, so it runs alone.
set_tests_properties(cli_accuracy_quick PROPERTIES RUN_SERIAL TRUE)

# The installed tree works for a user: CLI, data, plot script (tests/install/run.sh).
add_test(NAME install_prefix
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/run.sh ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/install-test)
set_tests_properties(install_prefix PROPERTIES LABELS "consumer" TIMEOUT 300
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1$<$<TARGET_EXISTS:jamvib_python>:;JAMVIB_PYTHON_MODULE_INTERPRETER=${Python_EXECUTABLE}>")

# Fuzzing of the packing reader (issue 25): a deterministic mutation driver over
# tests/fuzz/corpus, bounded in time (iterations) and memory (setrlimit in the driver).
add_executable(fuzz_packing_reader fuzz/fuzz_packing_reader.cpp fuzz/packing_harness.cpp fuzz/limits.cpp)
target_include_directories(fuzz_packing_reader PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fuzz_packing_reader PRIVATE jamvib PkgConfig::HDF5)
add_test(NAME fuzz_packing_reader COMMAND fuzz_packing_reader ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus 2000)
set_tests_properties(fuzz_packing_reader PROPERTIES LABELS "fuzz" TIMEOUT 300)
if(JAMVIB_LIBFUZZER)
  add_executable(fuzz_packing_libfuzzer fuzz/libfuzzer_packing.cpp fuzz/packing_harness.cpp)
  target_include_directories(fuzz_packing_libfuzzer PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_packing_libfuzzer PRIVATE jamvib PkgConfig::HDF5)
  target_link_options(fuzz_packing_libfuzzer PRIVATE -fsanitize=fuzzer)
  add_executable(fuzz_scene_libfuzzer fuzz/libfuzzer_scene.cpp fuzz/scene_harness.cpp)
  target_include_directories(fuzz_scene_libfuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_scene_libfuzzer PRIVATE jamvib)
  target_link_options(fuzz_scene_libfuzzer PRIVATE -fsanitize=fuzzer)
endif()
# The same for the scene parser and planner: mutations of data/scenes and of the edge cases
# in tests/fuzz/scene_corpus.
add_executable(fuzz_scene_parser fuzz/fuzz_scene_parser.cpp fuzz/scene_harness.cpp fuzz/limits.cpp)
target_include_directories(fuzz_scene_parser PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fuzz_scene_parser PRIVATE jamvib)
add_test(NAME fuzz_scene_parser
         COMMAND fuzz_scene_parser ${PROJECT_SOURCE_DIR}/data/scenes ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/scene_corpus 6000)
set_tests_properties(fuzz_scene_parser PROPERTIES LABELS "fuzz" TIMEOUT 120)

# docs/benchmarks.md is generated from docs/benchmarks/*.json: a record added without
# regenerating the page (or a hand edit of it) fails here.
if(JAMVIB_PYTHON)
  add_test(NAME docs_benchmarks_current
           COMMAND ${JAMVIB_PYTHON} ${PROJECT_SOURCE_DIR}/apps/bench/benchmarks_md.py --check)
  set_tests_properties(docs_benchmarks_current PROPERTIES LABELS "docs")
endif()

# The Python module (apps/python) with the interpreter it is built for: the module against
# independent routes (tests/python/test_jamvib.py) and the example, from the build tree.
if(TARGET jamvib_python)
  add_test(NAME python_module COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_jamvib.py)
  add_test(NAME python_example
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/apps/python/example.py --output-dir ${PROJECT_BINARY_DIR}/python-example)
  set_tests_properties(python_module python_example PROPERTIES LABELS "python" TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1$<$<TARGET_EXISTS:jamvib_cli>:;JAMVIB_CLI=$<TARGET_FILE:jamvib_cli>>")
endif()

# The sources follow .clang-format (STYLE rule 5): clang-format --dry-run --Werror on every
# tracked C++ file (.ci/install-deps installs clang-format).
find_program(CLANG_FORMAT_PROGRAM clang-format)
if(CLANG_FORMAT_PROGRAM)
  add_test(NAME format_check COMMAND bash ${PROJECT_SOURCE_DIR}/.ci/format-check)
  set_tests_properties(format_check PROPERTIES LABELS "format")
endif()
