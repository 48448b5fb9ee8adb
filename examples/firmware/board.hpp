// board.hpp — what the control step needs from the board: a 1 kHz timer interrupt, the sensors
// and the drives. control_step.cpp is written against this interface only; board_mps2.cpp
// implements it for QEMU's mps2-an500 (a simulated robot at rest), a real board with its encoder,
// accelerometer and drive drivers.
#pragma once

#include <cstdint>

namespace board {

/// Starts the periodic timer interrupt (SysTick_Handler) at `hz`.
void start_timer(std::uint32_t hz) noexcept;
/// Encoder angles θ_m of the three actuated joints [rad].
void read_encoders(float (&theta)[3]) noexcept;
/// Platform acceleration in the base frame with gravity removed [m/s²].
void read_accelerometer(float (&accel)[3]) noexcept;
/// Desired joint angles θ_d of sample `k` [rad] (from the trajectory planner).
void reference(std::uint32_t k, float (&theta_d)[3]) noexcept;
/// Torque commands for the three drives [N·m].
void write_torques(const float (&tau)[3]) noexcept;
/// Drives off (called when a step fails).
void disable_drives() noexcept;

}  // namespace board
