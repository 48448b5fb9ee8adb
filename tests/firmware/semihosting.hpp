// semihosting.hpp — output and exit code of a bare-metal image through Arm semihosting (the
// debugger, here QEMU with -semihosting-config enable=on,target=native, carries them out), and the
// startup facts the tests read: where the stack lies.
#pragma once

#include <cstddef>
#include <cstdint>

namespace firmware {

/// Writes a NUL-terminated string to the host's standard output.
void write(const char* text) noexcept;
/// Writes the decimal value of `v`.
void write_int(long long v) noexcept;
/// Writes `v` in scientific notation with 3 significant digits (e.g. "-1.23e-05"), "nan", "inf".
void write_sci(double v) noexcept;
/// Ends the program: the host process exits with `code` (SYS_EXIT_EXTENDED).
[[noreturn]] void exit(int code) noexcept;

/// The stack: [stack_limit(), stack_top()), growing down. At reset every word of it below the
/// reset handler's frame holds kStackPaint.
inline constexpr std::uint32_t kStackPaint = 0xA5A5A5A5u;
std::uintptr_t stack_limit() noexcept;
std::uintptr_t stack_top() noexcept;

/// The current stack pointer.
inline std::uintptr_t stack_pointer() noexcept {
  std::uintptr_t sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

/// Bytes of stack `f()` uses: the words below the caller's stack pointer (at most `depth` bytes
/// of them) are painted, `f` runs, and the lowest word that lost the paint marks the high-water
/// line. Includes the frame of `f` itself.
template <typename F>
std::size_t stack_usage(F&& f, std::size_t depth = 8192) noexcept {
  const std::uintptr_t sp = stack_pointer();
  const std::uintptr_t low = sp - depth > stack_limit() ? sp - depth : stack_limit();
  volatile std::uint32_t* const begin = reinterpret_cast<volatile std::uint32_t*>(low);
  volatile std::uint32_t* const end = reinterpret_cast<volatile std::uint32_t*>(sp);
  for (volatile std::uint32_t* p = begin; p < end; ++p) *p = kStackPaint;
  f();
  volatile std::uint32_t* p = begin;
  while (p < end && *p == kStackPaint) ++p;
  return static_cast<std::size_t>(reinterpret_cast<std::uintptr_t>(end) -
                                  reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace firmware
