# check_symbols.cmake — fails when a firmware image holds a heap or the C++ exception runtime:
#   cmake -DNM=arm-none-eabi-nm -DIMAGE=image.elf -P check_symbols.cmake
# Forbidden: the C allocator (malloc, free, calloc, realloc, their reentrant _r forms, sbrk),
# operator new/delete, std::string (basic_string), and the exception ABI (__cxa_*, the personality
# routine, _Unwind_*). Every symbol counts, defined or undefined. With -DEXPECT_FORBIDDEN=ON the
# verdict is reversed (the test that shows the check fires): it fails unless malloc and operator
# new are both found.
cmake_minimum_required(VERSION 3.18)
if(NOT NM OR NOT IMAGE)
  message(FATAL_ERROR "usage: cmake -DNM=<nm> -DIMAGE=<image.elf> -P check_symbols.cmake")
endif()
execute_process(COMMAND ${NM} --demangle ${IMAGE}
                OUTPUT_VARIABLE symbols RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} ${IMAGE} failed: ${err}")
endif()
string(REPLACE "\n" ";" lines "${symbols}")
set(bad "")
set(count 0)
foreach(line IN LISTS lines)
  # "<address> <type> <name>" or, undefined, "         U <name>"
  if(NOT line MATCHES "^[0-9a-fA-F ]* [A-Za-z] (.+)$")
    continue()
  endif()
  set(name "${CMAKE_MATCH_1}")
  math(EXPR count "${count} + 1")
  if(name MATCHES "^_?(malloc|free|calloc|realloc|memalign|aligned_alloc|posix_memalign|sbrk)(_r)?$"
     OR name MATCHES "^_sbrk(_r)?$"
     OR name MATCHES "operator new|operator delete|basic_string|__cxa_|__gxx_personality|_Unwind_")
    list(APPEND bad "${name}")
  endif()
endforeach()
if(count EQUAL 0)
  message(FATAL_ERROR "${IMAGE}: no symbols read (stripped image?)")
endif()
if(EXPECT_FORBIDDEN)
  if(NOT "malloc" IN_LIST bad OR NOT bad MATCHES "operator new")
    message(FATAL_ERROR "${IMAGE}: malloc and operator new not both detected; found: ${bad}")
  endif()
  message(STATUS "${IMAGE}: the check detects ${bad}")
  return()
endif()
if(bad)
  list(REMOVE_DUPLICATES bad)
  list(JOIN bad "\n  " bad_text)
  message(FATAL_ERROR "${IMAGE} uses the heap or the exception runtime:\n  ${bad_text}")
endif()
message(STATUS "${IMAGE}: ${count} symbols, no heap, no operator new, no std::string, no exception runtime")
