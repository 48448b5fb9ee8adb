// control_step.cpp — a 1 kHz timer-interrupt control step on a Cortex-M with an FPU
// (docs/embedded.md): at start-up the control loop is configured once, with the robot model and
// the tuning validated there; in the interrupt the sensors are read, the three estimators (AKF,
// LFDM, AMB) step, τ = PD(θ_d − θ_m) + λ ζ̂_AKF goes to the drives. Everything lives in static
// storage: no heap, no exceptions, and the interrupt's stack need is bounded (docs/embedded.md
// gives the measured figure).
#include <cstdint>

#include "board.hpp"
#include "deltaest/control/control_loop.hpp"

namespace {

using V3 = deltaest::Vec3<float>;
using deltaest::Status;

constexpr std::uint32_t kRateHz = 1000;
constexpr float kDt = 1.0f / kRateHz;  // T, the sample time every estimator is discretised for

// The state of the controller: estimators, PD, the last torque; 2144 bytes of .bss on a
// Cortex-M7 (docs/embedded.md).
deltaest::ControlLoop<float> g_loop;
V3 g_theta_prev;                       // the last encoder reading, for the backward difference
volatile std::uint32_t g_samples = 0;  // samples run
volatile Status g_status = Status::kOk;  // the first failure; the drives are then off

V3 vec(const float (&v)[3]) { return V3(v[0], v[1], v[2]); }

}  // namespace

/// Start-up, in thread mode before the timer runs: everything that may fail on a bad
/// configuration happens here, once.
Status control_start() noexcept {
  deltaest::DeltaRobot<float> robot;  // Table 2; configure(params) with your robot's parameters
  deltaest::ControlLoopConfig<float> config;  // the paper's tuning (Tables 4 and 5)
  config.compensation = deltaest::Compensation::kAkf;
  const Status s = g_loop.configure(robot, kDt, config);
  if (s != Status::kOk) return s;  // the loop is unchanged: nothing runs
  float theta[3];
  board::read_encoders(theta);
  g_theta_prev = vec(theta);
  board::start_timer(kRateHz);
  return Status::kOk;
}

std::uint32_t control_samples() noexcept { return g_samples; }
Status control_status() noexcept { return g_status; }

/// The timer interrupt: one sample, bounded time, no allocation.
extern "C" void SysTick_Handler() {
  if (g_status != Status::kOk) return;
  float theta[3], accel[3], theta_d[3];
  board::read_encoders(theta);
  board::read_accelerometer(accel);
  board::reference(g_samples, theta_d);

  deltaest::ControlInput<float> in;
  in.theta = vec(theta);
  in.dtheta = (in.theta - g_theta_prev) / kDt;  // backward-difference pseudo-measurement
  in.accel = vec(accel);
  in.theta_d = vec(theta_d);
  V3 tau;
  const Status s = g_loop.step(in, tau);  // AKF, LFDM, AMB, then PD + λζ̂
  if (s != Status::kOk) {                 // NaN from a sensor, a singular pose, ...
    board::disable_drives();              // the loop's state is as before the call
    g_status = s;
    return;
  }
  const float out[3] = {tau(0), tau(1), tau(2)};
  board::write_torques(out);
  g_theta_prev = in.theta;
  g_samples = g_samples + 1;
}
