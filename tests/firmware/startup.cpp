// startup.cpp — vector table, reset handler and semihosting of the bare-metal test images for the
// Cortex-M7 of QEMU's mps2-an500. The reset handler turns on the FPU (CP10/CP11 full access) before
// any floating-point instruction runs, copies .data from flash, clears .bss, paints the stack,
// runs the static constructors and calls firmware_main(), whose return value is the exit code.
#include <cstdint>

#include "semihosting.hpp"

extern "C" {
extern std::uint32_t __data_start[], __data_end[], __data_load[], __bss_start[], __bss_end[];
extern std::uint32_t __stack_limit[], __stack_top[];
extern void (*__init_array_start[])(), (*__init_array_end[])();
int firmware_main();
void deltaest_reset_handler();
[[noreturn]] void deltaest_reset_continue() noexcept;
}

namespace firmware {
namespace {

/// One semihosting call: operation `op`, argument `arg` (bkpt 0xAB in Thumb state).
std::uintptr_t semihost(std::uintptr_t op, const void* arg) noexcept {
  register std::uintptr_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

[[noreturn]] void fault() noexcept {
  write("firmware: processor fault\n");
  exit(3);
}

}  // namespace

void write(const char* text) noexcept { semihost(0x04, text); }  // SYS_WRITE0

void write_int(long long v) noexcept {
  char buf[24];
  char* p = buf + sizeof buf;
  *--p = '\0';
  const bool negative = v < 0;
  unsigned long long u = negative ? 0ull - static_cast<unsigned long long>(v) : v;
  do {
    *--p = static_cast<char>('0' + u % 10);
    u /= 10;
  } while (u != 0);
  if (negative) *--p = '-';
  write(p);
}

void write_sci(double v) noexcept {
  if (v != v) return write("nan");
  if (v < 0) {
    write("-");
    v = -v;
  }
  if (v > 1.7e308) return write("inf");
  int exponent = 0;
  if (v != 0) {
    while (v >= 10) v /= 10, ++exponent;
    while (v < 1) v *= 10, --exponent;
  }
  long digits = static_cast<long>(v * 100 + 0.5);  // 3 significant digits
  if (digits >= 1000) digits /= 10, ++exponent;
  const char text[] = {static_cast<char>('0' + digits / 100), '.',
                       static_cast<char>('0' + digits / 10 % 10),
                       static_cast<char>('0' + digits % 10), 'e', exponent < 0 ? '-' : '+', '\0'};
  write(text);
  const int e = exponent < 0 ? -exponent : exponent;
  if (e < 10) write("0");
  write_int(e);
}

void exit(int code) noexcept {
  // ADP_Stopped_ApplicationExit with the exit code as subcode.
  const std::uintptr_t block[2] = {0x20026, static_cast<std::uintptr_t>(code)};
  semihost(0x20, block);  // SYS_EXIT_EXTENDED
  for (;;) {
  }
}

std::uintptr_t stack_limit() noexcept { return reinterpret_cast<std::uintptr_t>(__stack_limit); }
std::uintptr_t stack_top() noexcept { return reinterpret_cast<std::uintptr_t>(__stack_top); }

}  // namespace firmware

/// After the FPU is on: memory, constructors, the program.
extern "C" __attribute__((used)) void deltaest_reset_continue() noexcept {
  std::uint32_t* dst = __data_start;
  for (const std::uint32_t* src = __data_load; dst < __data_end;) *dst++ = *src++;
  for (std::uint32_t* p = __bss_start; p < __bss_end; ++p) *p = 0;
  const std::uintptr_t sp = firmware::stack_pointer();
  for (volatile std::uint32_t* p = __stack_limit; reinterpret_cast<std::uintptr_t>(p) < sp; ++p) {
    *p = firmware::kStackPaint;
  }
  for (auto* f = __init_array_start; f < __init_array_end; ++f) (*f)();
  firmware::exit(firmware_main());
}

/// Reset: the FPU on first (CPACR.CP10/CP11 = full access), then the C++ part.
extern "C" __attribute__((naked, noreturn)) void deltaest_reset_handler() {
  asm volatile(
      "ldr r0, =0xE000ED88\n"
      "ldr r1, [r0]\n"
      "orr r1, r1, #(0xF << 20)\n"
      "str r1, [r0]\n"
      "dsb\n"
      "isb\n"
      "b deltaest_reset_continue\n");
}

extern "C" {
void deltaest_unexpected_exception() {  // the type of a handler, so that it can be aliased
  firmware::write("firmware: unexpected interrupt\n");
  firmware::exit(4);
}
/// The SysTick handler; an image that starts the SysTick timer defines its own.
void SysTick_Handler() __attribute__((weak, alias("deltaest_unexpected_exception")));
}

using Handler = void (*)();
/// The Cortex-M vector table: initial stack pointer, then the handlers of exceptions 1..15.
extern "C" __attribute__((section(".vectors"), used)) const Handler deltaest_vectors[16] = {
    reinterpret_cast<Handler>(__stack_top),
    deltaest_reset_handler,
    deltaest_unexpected_exception,  // NMI
    firmware::fault,       // HardFault
    firmware::fault,       // MemManage
    firmware::fault,       // BusFault
    firmware::fault,       // UsageFault
    nullptr, nullptr, nullptr, nullptr,
    deltaest_unexpected_exception,  // SVCall
    deltaest_unexpected_exception,  // DebugMonitor
    nullptr,
    deltaest_unexpected_exception,  // PendSV
    SysTick_Handler,
};
