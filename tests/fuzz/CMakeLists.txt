# tests/fuzz/CMakeLists.txt — one libFuzzer executable per per-sample model function
# (docs/realtime.md, "Sanitizers and fuzzing"). Configured by -DDELTAEST_BUILD_FUZZERS=ON with
# Clang, which instruments the whole build with AddressSanitizer, UndefinedBehaviorSanitizer and
# coverage (top-level CMakeLists.txt); scripts/fuzz.sh builds and runs them.
set(DELTAEST_FUZZERS
  fuzz_ik fuzz_fk fuzz_jacobian fuzz_jacobian_dot fuzz_forward_dynamics)
foreach(name IN LISTS DELTAEST_FUZZERS)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE deltaest::deltaest)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(deltaest_fuzzers DEPENDS ${DELTAEST_FUZZERS})
# The list scripts/fuzz.sh runs.
string(REPLACE ";" " " _deltaest_fuzzer_list "${DELTAEST_FUZZERS}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/harnesses.txt "${_deltaest_fuzzer_list}\n")
