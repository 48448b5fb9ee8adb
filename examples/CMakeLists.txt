# examples/CMakeLists.txt — the in-tree build of the C++ example (DELTAEST_BUILD_EXAMPLES=ON).
# The same source builds out of tree against an installed package through examples/cpp/
# CMakeLists.txt, which uses only find_package(deltaest CONFIG); tests/test_install.py does that.
add_executable(deltaest_control_loop cpp/control_loop.cpp)
target_link_libraries(deltaest_control_loop PRIVATE deltaest::sim)
target_compile_options(deltaest_control_loop PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
