# arm-none-eabi-cortex-m7.cmake — cross-compiles deltaest for a bare-metal Cortex-M7 with its
# single-precision FPU (FPv5-SP-D16, hard-float ABI), as firmware is built: no exceptions, no RTTI,
# unused functions and data dropped at link time. Debian's gcc-arm-none-eabi with newlib.
#
#   cmake -S . -B build/cortex-m7 -G Ninja \
#     --toolchain cmake/toolchains/arm-none-eabi-cortex-m7.cmake -DDELTAEST_CORE_ONLY=ON
#
# DELTAEST_ARM_FPU=fpv5-d16 selects the double-precision FPU of a Cortex-M7 that has one
# (docs/embedded.md: float against double).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
# No host executable can be linked without a startup file and a linker script, so CMake's
# compiler checks build a static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(DELTAEST_ARM_FPU fpv5-sp-d16 CACHE STRING "Cortex-M7 FPU: fpv5-sp-d16 (float only) or fpv5-d16")
set(_deltaest_m7 "-mcpu=cortex-m7 -mthumb -mfpu=${DELTAEST_ARM_FPU} -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${_deltaest_m7} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT
    "${_deltaest_m7} -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti \
-fno-threadsafe-statics")
set(CMAKE_ASM_FLAGS_INIT "${_deltaest_m7}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${_deltaest_m7} -Wl,--gc-sections")
# Strict ISO C++17 (-std=c++17, not the compiler's default gnu++17): no M_PI or other
# extensions of newlib's headers.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Headers and libraries of the target only; programs (ctest's helpers) from the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
