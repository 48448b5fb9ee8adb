# examples/cpp/CMakeLists.txt — a standalone consumer of an installed deltaest: nothing but
# find_package(deltaest CONFIG) and the deltaest::sim target (the simulated robot; it links
# deltaest::deltaest, the controller side). Build it against an install:
#   cmake -S examples/cpp -B build/example -DCMAKE_PREFIX_PATH=<deltaest install prefix>
#   cmake --build build/example && ./build/example/app
cmake_minimum_required(VERSION 3.18)
project(deltaest_control_loop_example LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(deltaest CONFIG REQUIRED)

add_executable(app control_loop.cpp)
target_link_libraries(app PRIVATE deltaest::sim)
