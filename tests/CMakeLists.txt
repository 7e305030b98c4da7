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
      target_link_libraries(test_${module} PRIVATE jamvib GTest::gtest_main)
      gtest_discover_tests(test_${module} PROPERTIES LABELS "unit;${module}" DISCOVERY_TIMEOUT 60)
    endif()
  endif()
endforeach()

# The installed package works for an outside project (find_package + jamvib::jamvib).
add_test(NAME consumer_find_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer-test -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(consumer_find_package PROPERTIES LABELS "consumer" TIMEOUT 300)
