cmake_minimum_required(VERSION 3.18)
# The one place the version number lives: Python reads it through scikit-build-core's regex
# provider (pyproject.toml), C++ through the generated deltaest/version.hpp.
project(deltaest VERSION 0.1.0 LANGUAGES CXX)

if(SKBUILD)
  set(_deltaest_python_default ON)
else()
  set(_deltaest_python_default OFF)
endif()
option(DELTAEST_BUILD_PYTHON "Build the Python extension module" ${_deltaest_python_default})
option(DELTAEST_BUILD_TESTS "Build the C++ tests" OFF)
option(DELTAEST_BUILD_BENCH "Build the Google Benchmark microbenchmarks" OFF)
option(DELTAEST_BUILD_EXAMPLES "Build the C++ examples" OFF)
# The library a controller links and nothing else, for firmware and cross builds (docs/embedded.md).
option(DELTAEST_CORE_ONLY
  "Build only the core library deltaest (model, estimation, control): no Python, no simulation, \
no tests, benchmarks or examples" OFF)
if(DELTAEST_CORE_ONLY)
  foreach(_deltaest_part PYTHON TESTS BENCH EXAMPLES)
    if(DELTAEST_BUILD_${_deltaest_part})
      message(FATAL_ERROR "DELTAEST_CORE_ONLY=ON builds the core library alone; "
                          "it cannot be combined with DELTAEST_BUILD_${_deltaest_part}=ON")
    endif()
  endforeach()
endif()
set(DELTAEST_ARCH_FLAGS "" CACHE STRING
  "Instruction-set flags for the controller the library is built for, e.g. -march=x86-64-v3 or \
-mcpu=cortex-a53; empty (the default) keeps the compiler's portable baseline")

option(DELTAEST_SANITIZE
  "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer (GCC or Clang); the \
first report aborts the program" OFF)
option(DELTAEST_BUILD_FUZZERS "Build the libFuzzer harnesses of tests/fuzz (Clang only)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.3 NO_MODULE QUIET)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR
    "deltaest needs Eigen 3.3 or newer, which was not found.\n"
    "On Debian/Ubuntu install it with:  apt-get install libeigen3-dev\n"
    "or point CMake at it with -DEigen3_DIR=<prefix>/share/eigen3/cmake")
endif()

include(GNUInstallDirs)

# ---- sanitizer and fuzzing builds (docs/realtime.md, "Sanitizers and fuzzing") -------------
# Directory-wide, so the library, the tests and the harnesses are all instrumented alike.
if(DELTAEST_SANITIZE OR DELTAEST_BUILD_FUZZERS)
  if(DELTAEST_BUILD_PYTHON)
    message(FATAL_ERROR "DELTAEST_SANITIZE and DELTAEST_BUILD_FUZZERS need DELTAEST_BUILD_PYTHON=OFF")
  endif()
  set(_deltaest_sanitizers address,undefined)
  add_compile_options(-fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fno-sanitize-recover=all)
endif()
if(DELTAEST_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DELTAEST_BUILD_FUZZERS needs Clang (libFuzzer), e.g. CXX=clang++-14")
  endif()
  # Coverage instrumentation everywhere; only the harnesses link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,${_deltaest_sanitizers})
  add_link_options(-fsanitize=${_deltaest_sanitizers})
elseif(DELTAEST_SANITIZE)
  add_compile_options(-fsanitize=${_deltaest_sanitizers})
  add_link_options(-fsanitize=${_deltaest_sanitizers})
endif()

configure_file(cpp/include/deltaest/version.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/deltaest/version.hpp @ONLY)

# ---- the C++ libraries -----------------------------------------------------------------------
# deltaest (deltaest::deltaest): what runs inside a controller: model, estimation, control.
# deltaest_sim (deltaest::sim): the experiment around it: plant, trajectories, noise, sensors,
# simulate(); it links deltaest. docs/architecture.md says which header may include which.
add_library(deltaest STATIC cpp/src/model.cpp cpp/src/estimation.cpp cpp/src/estimation_joints.cpp
            cpp/src/observers.cpp cpp/src/control.cpp)
add_library(deltaest::deltaest ALIAS deltaest)
target_compile_features(deltaest PUBLIC cxx_std_17)
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Generic")  # bare metal: no shared objects, no GOT
  set_target_properties(deltaest PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
target_include_directories(deltaest PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(deltaest PUBLIC Eigen3::Eigen)
# Warnings only for our own build.
target_compile_options(deltaest PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
# ISA flags only when asked for, and then PUBLIC: Eigen's alignment of fixed-size members depends
# on the vector width, so every translation unit that shares deltaest objects must be compiled
# with the same flags (docs/realtime.md). The installed package config carries them.
if(DELTAEST_ARCH_FLAGS)
  separate_arguments(_deltaest_arch_flags NATIVE_COMMAND "${DELTAEST_ARCH_FLAGS}")
  target_compile_options(deltaest PUBLIC ${_deltaest_arch_flags})
  message(STATUS "deltaest: built for ${DELTAEST_ARCH_FLAGS} (also required of its users)")
endif()

if(NOT DELTAEST_CORE_ONLY)
  add_library(deltaest_sim STATIC cpp/src/simulation.cpp)
  add_library(deltaest::sim ALIAS deltaest_sim)
  set_target_properties(deltaest_sim PROPERTIES EXPORT_NAME sim POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(deltaest_sim PUBLIC deltaest)
  target_compile_options(deltaest_sim PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
endif()

# ---- the Python extension -------------------------------------------------------------------
if(DELTAEST_BUILD_PYTHON)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB DELTAEST_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp)
  python_add_library(_core MODULE ${DELTAEST_BINDINGS} WITH_SOABI)
  target_link_libraries(_core PRIVATE deltaest_sim pybind11::headers)
  target_compile_definitions(_core PRIVATE DELTAEST_VERSION_INFO=${PROJECT_VERSION})
  install(TARGETS _core DESTINATION deltaest COMPONENT python)
endif()

# ---- C++ tests, benchmarks, examples --------------------------------------------------------
if(DELTAEST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
if(DELTAEST_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(DELTAEST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DELTAEST_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# ---- install rules for C++ users (never inside a Python wheel) ------------------------------
if(NOT SKBUILD)
  include(CMakePackageConfigHelpers)
  set(_deltaest_installed deltaest)
  if(TARGET deltaest_sim)
    list(APPEND _deltaest_installed deltaest_sim)
  endif()
  install(TARGETS ${_deltaest_installed} EXPORT deltaestTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY cpp/include/deltaest DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp")
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/deltaest/version.hpp
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/deltaest)
  install(EXPORT deltaestTargets NAMESPACE deltaest::
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/deltaest)
  configure_package_config_file(cmake/deltaestConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/deltaestConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/deltaest)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/deltaestConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/deltaestConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/deltaestConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/deltaest)
endif()
