# tests/firmware/host — the host half of the bare-metal test: record_run, built with the host
# compiler against the host's float build of deltaest (tests/firmware/CMakeLists.txt builds this
# project as an external project).
cmake_minimum_required(VERSION 3.18)
project(deltaest_record_run LANGUAGES CXX)

add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../.. deltaest EXCLUDE_FROM_ALL)
add_executable(record_run ../record_run.cpp)
target_link_libraries(record_run PRIVATE deltaest::sim)
target_compile_options(record_run PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
