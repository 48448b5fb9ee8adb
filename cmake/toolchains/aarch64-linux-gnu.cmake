# aarch64-linux-gnu.cmake — cross-compiles deltaest and its C++ suite for ARM64 Linux controllers
# (Jetson, Raspberry Pi class) with Debian's g++-aarch64-linux-gnu; ctest runs the test programs
# under qemu-aarch64 user-mode emulation with the cross sysroot /usr/aarch64-linux-gnu.
#
#   cmake -S . -B build/aarch64 -G Ninja --toolchain cmake/toolchains/aarch64-linux-gnu.cmake \
#     -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_GTEST_SOURCE_DIR=/usr/src/googletest
#   cmake --build build/aarch64 -j 2 && ctest --test-dir build/aarch64
#
# Eigen is header-only: the host's /usr/include/eigen3 serves. GoogleTest is built from its
# sources with the cross compiler (DELTAEST_GTEST_SOURCE_DIR, tests/cpp/CMakeLists.txt), since
# the host's libgtest is x86-64.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

set(DELTAEST_AARCH64_SYSROOT /usr/aarch64-linux-gnu CACHE PATH "Target libraries for qemu-aarch64")
# GCC's notes that the AAPCS64 passing of some aggregates changed in GCC 10 concern mixing objects
# compiled by older compilers, not this build.
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi")

set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L ${DELTAEST_AARCH64_SYSROOT})

# Libraries and headers from the target's prefix only, so that no x86-64 library is picked up;
# Eigen's package files are architecture-independent and are taken from the host.
set(CMAKE_FIND_ROOT_PATH ${DELTAEST_AARCH64_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
if(NOT DEFINED Eigen3_DIR AND EXISTS /usr/share/eigen3/cmake/Eigen3Config.cmake)
  set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen's (header-only) package files")
endif()
