// board_mps2.cpp — board.hpp for QEMU's mps2-an500 (Cortex-M7, 25 MHz): SysTick as the control
// timer, and in place of sensors a robot held at rest at the workspace centre while θ_d moves by a
// few milliradians. main() runs control_start(), sleeps until 500 samples have run and reports
// through semihosting (tests/firmware/startup.cpp): exit code 0 when every step succeeded.
#include <cmath>
#include <cstdint>

#include "board.hpp"
#include "deltaest/status.hpp"
#include "semihosting.hpp"

deltaest::Status control_start() noexcept;
std::uint32_t control_samples() noexcept;
deltaest::Status control_status() noexcept;

namespace {

constexpr std::uint32_t kCpuHz = 25'000'000;  // the SysTick clock of mps2-an500 (processor clock)
constexpr std::uint32_t kSamples = 500;
// Joint angles of the Table 2 robot with the platform at (0, 0, −0.42) m [rad].
constexpr float kTheta0 = 0.24926f;

volatile std::uint32_t& reg(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}
volatile float g_torque[3];
volatile bool g_drives_on = true;

}  // namespace

namespace board {

void start_timer(std::uint32_t hz) noexcept {
  reg(0xE000E014) = kCpuHz / hz - 1;  // SYST_RVR: reload
  reg(0xE000E018) = 0;                // SYST_CVR: restart
  reg(0xE000E010) = 0x7;              // SYST_CSR: processor clock, interrupt, enable
}
void read_encoders(float (&theta)[3]) noexcept {
  for (float& t : theta) t = kTheta0;
}
void read_accelerometer(float (&accel)[3]) noexcept {
  for (float& a : accel) a = 0.0f;
}
void reference(std::uint32_t k, float (&theta_d)[3]) noexcept {
  for (int i = 0; i < 3; ++i) theta_d[i] = kTheta0 + 0.005f * std::sin(0.01f * float(k) + 2.1f * float(i));
}
void write_torques(const float (&tau)[3]) noexcept {
  for (int i = 0; i < 3; ++i) g_torque[i] = tau[i];
}
void disable_drives() noexcept { g_drives_on = false; }

}  // namespace board

extern "C" int firmware_main() {
  if (const deltaest::Status s = control_start(); s != deltaest::Status::kOk) {
    firmware::write("control_start failed: ");
    firmware::write(deltaest::to_string(s));
    firmware::write("\n");
    return 2;
  }
  while (control_samples() < kSamples && control_status() == deltaest::Status::kOk) {
    asm volatile("wfi");
  }
  reg(0xE000E010) = 0;  // timer off
  if (control_status() != deltaest::Status::kOk) {
    firmware::write("control step failed: ");
    firmware::write(deltaest::to_string(control_status()));
    firmware::write("\n");
    return 1;
  }
  firmware::write("1 kHz control step: ");
  firmware::write_int(control_samples());
  firmware::write(" samples in the SysTick interrupt, last torque ");
  for (int i = 0; i < 3; ++i) {
    firmware::write_sci(g_torque[i]);
    firmware::write(i < 2 ? ", " : " N m\n");
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(g_torque[i]) || !g_drives_on) return 1;
  }
  return 0;
}
