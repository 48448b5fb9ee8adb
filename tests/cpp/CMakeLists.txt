find_package(GTest REQUIRED)
include(GoogleTest)

# Each test file runs its suites for double and float.
#   deltaest_cpp_tests       the model and the estimators (test_model.cpp, test_estimators.cpp)
#   deltaest_realtime_tests  test_realtime.cpp alone: it compiles Eigen with the runtime
#                            allocation check, and the linker keeps one copy of each inline Eigen
#                            function per program. Linked together with other test files, an
#                            unchecked copy (e.g. of Eigen::internal::aligned_malloc, emitted out
#                            of line in an AVX build) could replace the checked one.
function(deltaest_add_test_executable name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE deltaest::deltaest GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

deltaest_add_test_executable(deltaest_cpp_tests test_model.cpp test_estimators.cpp)
deltaest_add_test_executable(deltaest_realtime_tests test_realtime.cpp)
