# tests/fuzz/CMakeLists.txt — one libFuzzer executable per per-sample function
# (docs/realtime.md, "Sanitizers and fuzzing"). Configured by -DDELTAEST_BUILD_FUZZERS=ON with
# Clang, which instruments the whole build with AddressSanitizer, UndefinedBehaviorSanitizer and
# coverage (top-level CMakeLists.txt); scripts/fuzz.sh builds and runs them.
set(DELTAEST_FUZZERS
  fuzz_ik fuzz_fk fuzz_jacobian fuzz_jacobian_dot fuzz_forward_dynamics
  fuzz_akf fuzz_akf_decoupled fuzz_lfdm fuzz_amb fuzz_momentum_observer fuzz_eso
  fuzz_model_aided_akf fuzz_pd_controller fuzz_control_loop)
# What the harnesses share, compiled once (fuzz_input.hpp).
add_library(deltaest_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(deltaest_fuzz_support PUBLIC deltaest::deltaest)
foreach(name IN LISTS DELTAEST_FUZZERS)
  if(name STREQUAL "fuzz_akf_decoupled")  # the AKF harness, on the other filter
    add_executable(${name} fuzz_akf.cpp)
    target_compile_definitions(${name} PRIVATE DELTAEST_FUZZ_AKF_DECOUPLED)
  else()
    add_executable(${name} ${name}.cpp)
  endif()
  target_link_libraries(${name} PRIVATE deltaest_fuzz_support)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(deltaest_fuzzers DEPENDS ${DELTAEST_FUZZERS})
# The list scripts/fuzz.sh runs.
string(REPLACE ";" " " _deltaest_fuzzer_list "${DELTAEST_FUZZERS}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/harnesses.txt "${_deltaest_fuzzer_list}\n")
