# tests/firmware — the bare-metal test of deltaest on a Cortex-M7 under QEMU (mps2-an500),
# docs/embedded.md. A project of its own, configured with the Cortex-M7 toolchain:
#
#   cmake -S tests/firmware -B build/firmware -G Ninja
#   cmake --build build/firmware -j 2 && ctest --test-dir build/firmware --output-on-failure
#
# It builds the core library for the target (DELTAEST_CORE_ONLY), the host program record_run
# (host compiler, external project), which records a closed-loop run and the host float build's
# outputs as constant data, and the test image that replays it. The toolchain defaults to
# cmake/toolchains/arm-none-eabi-cortex-m7.cmake. Tests: the image under QEMU, and
# its symbols (no heap, no exception runtime), and the same for the 1 kHz interrupt example of
# examples/firmware. Target `footprint` prints the flash table of docs/embedded.md.
cmake_minimum_required(VERSION 3.18)
if(NOT CMAKE_TOOLCHAIN_FILE)
  set(CMAKE_TOOLCHAIN_FILE
      ${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/toolchains/arm-none-eabi-cortex-m7.cmake)
endif()
project(deltaest_firmware_tests LANGUAGES CXX)

if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  message(FATAL_ERROR "tests/firmware builds bare-metal Arm images, not for ${CMAKE_SYSTEM_NAME} "
                      "${CMAKE_SYSTEM_PROCESSOR}: use cmake/toolchains/arm-none-eabi-cortex-m7.cmake")
endif()
set(DELTAEST_FIRMWARE_SAMPLES 2000 CACHE STRING "Samples (1 ms each) of the recorded run")
find_program(DELTAEST_QEMU_SYSTEM_ARM qemu-system-arm REQUIRED)

set(DELTAEST_CORE_ONLY ON)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. deltaest EXCLUDE_FROM_ALL)

# ---- the host side: record_run and the recorded run ------------------------------------------
# DELTAEST_RECORD_RUN: a record_run a host Release build of deltaest with DELTAEST_BUILD_TESTS=ON
# has built already (<build>/tests/cpp/record_run; scripts/test.sh passes its portable build's),
# so that the host library is not compiled once more here. Empty: built here, as an external
# project (tests/firmware/host).
set(DELTAEST_RECORD_RUN "" CACHE FILEPATH "A prebuilt host record_run (empty: build one)")
if(DELTAEST_RECORD_RUN)
  if(NOT EXISTS ${DELTAEST_RECORD_RUN})
    message(FATAL_ERROR "DELTAEST_RECORD_RUN=${DELTAEST_RECORD_RUN} does not exist")
  endif()
  set(_record_run ${DELTAEST_RECORD_RUN})
  set(_record_run_target "")
else()
  include(ExternalProject)
  set(_record_run ${CMAKE_CURRENT_BINARY_DIR}/host/record_run)
  ExternalProject_Add(record_run_host
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/host
    BINARY_DIR ${CMAKE_CURRENT_BINARY_DIR}/host
    CMAKE_ARGS -DCMAKE_BUILD_TYPE=Release
    BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> --target record_run
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${_record_run})
  set(_record_run_target record_run_host)
endif()
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/recorded_run.cpp
  COMMAND ${_record_run} ${DELTAEST_FIRMWARE_SAMPLES} ${CMAKE_CURRENT_BINARY_DIR}/recorded_run.cpp
  DEPENDS ${_record_run_target} ${_record_run}
  COMMENT "Recording ${DELTAEST_FIRMWARE_SAMPLES} samples with the host float build")

# ---- the images ------------------------------------------------------------------------------
set(_linker_script ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld)
add_library(firmware_startup OBJECT startup.cpp)
target_compile_options(firmware_startup PRIVATE -Wall -Wextra -Wpedantic)

# deltaest_firmware_image(name sources...): a bare-metal image for mps2-an500 (add deltaest to
# it with target_link_libraries).
function(deltaest_firmware_image name)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:firmware_startup>)
  set_target_properties(${name} PROPERTIES SUFFIX .elf LINK_DEPENDS ${_linker_script})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -Wall -Wextra -Wpedantic)
  target_link_options(${name} PRIVATE -nostartfiles -T${_linker_script}
                      -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map)
endfunction()

deltaest_firmware_image(deltaest_firmware_test firmware_test.cpp
                        ${CMAKE_CURRENT_BINARY_DIR}/recorded_run.cpp)
target_link_libraries(deltaest_firmware_test PRIVATE deltaest::deltaest)

enable_testing()
set(_qemu ${DELTAEST_QEMU_SYSTEM_ARM} -M mps2-an500 -nographic
    -semihosting-config enable=on,target=native -kernel)
add_test(NAME firmware_replay_qemu COMMAND ${_qemu} $<TARGET_FILE:deltaest_firmware_test>)
set_tests_properties(firmware_replay_qemu PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "PASS:")

# The 1 kHz timer-interrupt example of examples/firmware, run for 500 SysTick interrupts.
set(_example ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/firmware)
deltaest_firmware_image(deltaest_firmware_example ${_example}/control_step.cpp
                        ${_example}/board_mps2.cpp)
target_include_directories(deltaest_firmware_example PRIVATE ${_example})
target_link_libraries(deltaest_firmware_example PRIVATE deltaest::deltaest)
add_test(NAME firmware_example_qemu COMMAND ${_qemu} $<TARGET_FILE:deltaest_firmware_example>)
set_tests_properties(firmware_example_qemu PROPERTIES TIMEOUT 120)
add_test(NAME firmware_example_no_heap
         COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DIMAGE=$<TARGET_FILE:deltaest_firmware_example>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)

# No heap and no exception runtime in the image (check_symbols.cmake), and the check shown to
# fire on a probe image that calls malloc and operator new.
add_test(NAME firmware_no_heap
         COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DIMAGE=$<TARGET_FILE:deltaest_firmware_test>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)

# Single precision only in the per-sample code (check_float_only.py): the call graph of the steps
# holds no soft-float double routine and no double libm function; shown to fire on the test's
# own number printer, which computes in double.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(DELTAEST_ARM_OBJDUMP arm-none-eabi-objdump REQUIRED)
set(_float_only ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_float_only.py)
add_test(NAME firmware_steps_float_only
         COMMAND ${_float_only} ${DELTAEST_ARM_OBJDUMP} $<TARGET_FILE:deltaest_firmware_test>
                 "^firmware::Components::step_")
add_test(NAME firmware_example_interrupt_float_only
         COMMAND ${_float_only} ${DELTAEST_ARM_OBJDUMP} $<TARGET_FILE:deltaest_firmware_example>
                 "^SysTick_Handler$")
add_test(NAME firmware_float_only_check_fires
         COMMAND ${_float_only} --expect-double ${DELTAEST_ARM_OBJDUMP}
                 $<TARGET_FILE:deltaest_firmware_test> "^firmware::write_sci")

deltaest_firmware_image(deltaest_firmware_heap_probe heap_probe.cpp)
target_link_options(deltaest_firmware_heap_probe PRIVATE --specs=nosys.specs)
add_test(NAME firmware_no_heap_check_fires
         COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DEXPECT_FORBIDDEN=ON
                 -DIMAGE=$<TARGET_FILE:deltaest_firmware_heap_probe>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)

# ---- footprint: `cmake --build build/firmware --target footprint` prints the flash table --------
add_custom_target(footprint
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/footprint.py ${DELTAEST_ARM_OBJDUMP}
          ${CMAKE_NM} $<TARGET_FILE:deltaest_firmware_test>
  DEPENDS deltaest_firmware_test
  VERBATIM)
