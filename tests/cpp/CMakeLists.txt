find_package(GTest REQUIRED)

# One binary per scalar-independent area; each test file runs its suite for double and float.
file(GLOB DELTAEST_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(deltaest_cpp_tests ${DELTAEST_TEST_SOURCES})
target_link_libraries(deltaest_cpp_tests PRIVATE deltaest::deltaest GTest::gtest GTest::gtest_main)
target_compile_options(deltaest_cpp_tests PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
include(GoogleTest)
gtest_discover_tests(deltaest_cpp_tests DISCOVERY_TIMEOUT 60)
