# DELTAEST_TEST_OPTIMIZATION: compiler flags for the test programs' own files (and GoogleTest when
# built from its sources below), after the build type's: -Og in the sanitizer stage of
# scripts/test.sh. The libraries keep the build type's optimisation, so the code under test is
# compiled as a user compiles it; the test files, mostly template instantiations and Eigen
# expressions of their own, compile faster (a third for most files; docs/realtime.md,
# "Sanitizers and fuzzing").
set(DELTAEST_TEST_OPTIMIZATION "" CACHE STRING "Extra compile flags of the test programs' own files")
separate_arguments(_deltaest_test_optimization UNIX_COMMAND "${DELTAEST_TEST_OPTIMIZATION}")

# GoogleTest: the installed package, or, for a cross build whose target has no libgtest
# (cmake/toolchains/aarch64-linux-gnu.cmake), built here from its sources, e.g. /usr/src/googletest.
set(DELTAEST_GTEST_SOURCE_DIR "" CACHE PATH "GoogleTest sources to build instead of find_package")
if(DELTAEST_GTEST_SOURCE_DIR)
  set(BUILD_GMOCK OFF CACHE BOOL "")
  set(INSTALL_GTEST OFF CACHE BOOL "")
  add_subdirectory(${DELTAEST_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  target_compile_options(gtest PRIVATE ${_deltaest_test_optimization})
  target_compile_options(gtest_main PRIVATE ${_deltaest_test_optimization})
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

# Each test file runs its suites for double and float. Every test carries its program's name as a
# ctest label, so that a stage runs one program's tests: ctest -L '^deltaest_realtime_tests$'.
#   deltaest_cpp_tests       the model, the estimators and the plant integrators (test_model.cpp,
#                            test_estimators.cpp, test_integrator.cpp), inputs at the edges
#                            (test_robustness.cpp), the fault policy (test_faults.cpp)
#   deltaest_observer_tests  the momentum observer, the ESO, the model-aided AKF (test_observers.cpp)
#   deltaest_joint_tests     the estimators on N joints (test_joints.cpp), the library's N = 1, 6
#   deltaest_realtime_tests  test_realtime.cpp alone: it compiles Eigen with the runtime
#                            allocation check, and the linker keeps one copy of each inline Eigen
#                            function per program. Linked together with other test files, an
#                            unchecked copy (e.g. of Eigen::internal::aligned_malloc, emitted out
#                            of line in an AVX build) could replace the checked one.
function(deltaest_add_test_executable name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE deltaest::sim GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>
                                         ${_deltaest_test_optimization})
  if(DELTAEST_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # The test files only, not the library: GCC's use-after-scope instrumentation together with
    # UndefinedBehaviorSanitizer makes their Eigen-heavy code 2.5-3x slower to compile
    # (test_integrator.cpp: 144 s of CPU with it, 58 s without, docs/realtime.md). The library
    # keeps it, and the libFuzzer build (Clang) keeps it everywhere.
    target_compile_options(${name} PRIVATE -fno-sanitize-address-use-after-scope)
  endif()
  if(DELTAEST_SANITIZE AND name STREQUAL "deltaest_realtime_tests")
    # One ctest test for the whole program: each of its processes first records a 2 s closed
    # loop, which takes some 20 s under AddressSanitizer, once per test if each ran alone.
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES LABELS ${name})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name})
  endif()
endfunction()

deltaest_add_test_executable(deltaest_cpp_tests test_model.cpp test_estimators.cpp test_integrator.cpp
                             test_robustness.cpp test_sensors.cpp test_faults.cpp)
deltaest_add_test_executable(deltaest_observer_tests test_observers.cpp)
deltaest_add_test_executable(deltaest_joint_tests test_joints.cpp)
deltaest_add_test_executable(deltaest_realtime_tests test_realtime.cpp)

# The host half of the bare-metal test (tests/firmware/record_run.cpp), built here as well: a
# firmware build takes it with -DDELTAEST_RECORD_RUN=<this build>/tests/cpp/record_run instead of
# compiling the host library once more (scripts/test.sh).
add_executable(record_run ../firmware/record_run.cpp)
target_link_libraries(record_run PRIVATE deltaest::sim)
target_compile_options(record_run PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
