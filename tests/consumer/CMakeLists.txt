# An outside project that uses the installed jamvib package, exactly as a user would.
cmake_minimum_required(VERSION 3.25)
project(jamvib_consumer LANGUAGES CXX)
find_package(jamvib REQUIRED CONFIG)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE jamvib::jamvib)
