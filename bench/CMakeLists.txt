# bench/CMakeLists.txt — deltaest_bench: Google Benchmark per-step latency benchmarks
# (mean and worst case). Build with CMAKE_BUILD_TYPE=Release (the top-level default). ISA flags
# come only from DELTAEST_ARCH_FLAGS, through the library's interface (docs/realtime.md).
find_package(benchmark REQUIRED)

if(NOT CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
  message(WARNING "deltaest_bench built with CMAKE_BUILD_TYPE='${CMAKE_BUILD_TYPE}': "
                  "its timings are not representative; configure with -DCMAKE_BUILD_TYPE=Release")
endif()

add_executable(deltaest_bench bench_main.cpp)
target_include_directories(deltaest_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(deltaest_bench PRIVATE deltaest::sim benchmark::benchmark)
target_compile_definitions(deltaest_bench PRIVATE
  DELTAEST_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  DELTAEST_BENCH_ARCH_FLAGS="${DELTAEST_ARCH_FLAGS}")
target_compile_options(deltaest_bench PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
