# footprint.cmake — the size table of docs/embedded.md from the footprint images:
#   cmake -DSIZE=arm-none-eabi-size -DNM=arm-none-eabi-nm "-DIMAGES=baseline=a.elf;akf=b.elf;..."
#         -P footprint.cmake
# Flash = text + data (initial values of .data are stored in flash); static RAM = data + bss,
# without the 32 KiB stack reserve of mps2_an500.ld; each as the increase over the baseline image.
# "deltaest code" sums the symbols of namespace deltaest in the image (nm --size-sort), the rest
# of the increase is libm, libgcc (soft double) and the inlined parts that nm cannot attribute.
cmake_minimum_required(VERSION 3.18)
set(stack_reserve 32768)
macro(measure image)
  execute_process(COMMAND ${SIZE} -B ${image} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${SIZE} ${image} failed")
  endif()
  string(REGEX MATCH "\n *([0-9]+) +([0-9]+) +([0-9]+)" _ "${out}")
  math(EXPR flash "${CMAKE_MATCH_1} + ${CMAKE_MATCH_2}")
  math(EXPR ram "${CMAKE_MATCH_2} + ${CMAKE_MATCH_3} - ${stack_reserve}")
  execute_process(COMMAND ${NM} --demangle --print-size --size-sort ${image} OUTPUT_VARIABLE syms)
  string(REPLACE "\n" ";" syms "${syms}")
  set(own 0)
  foreach(line IN LISTS syms)
    if(line MATCHES "^[0-9a-f]+ ([0-9a-f]+) [tT] deltaest::")
      math(EXPR own "${own} + 0x${CMAKE_MATCH_1}")
    endif()
  endforeach()
endmacro()

set(table "| image | flash [B] | static RAM [B] | of which deltaest code [B] |\n|---|---:|---:|---:|")
foreach(entry IN LISTS IMAGES)
  string(REGEX MATCH "^([^=]+)=(.*)$" _ "${entry}")
  set(name "${CMAKE_MATCH_1}")
  measure("${CMAKE_MATCH_2}")
  if(name STREQUAL "baseline")
    set(base_flash ${flash})
    set(base_ram ${ram})
    string(APPEND table "\n| baseline (startup, semihosting) | ${flash} | ${ram} | ${own} |")
  else()
    math(EXPR dflash "${flash} - ${base_flash}")
    math(EXPR dram "${ram} - ${base_ram}")
    string(APPEND table "\n| + ${name} | +${dflash} | +${dram} | ${own} |")
  endif()
endforeach()
message("${table}")
