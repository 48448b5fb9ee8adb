// replay.hpp — what the bare-metal test runs, compiled alike for the host (which records the
// expected outputs, record_run.cpp) and for the Cortex-M7 image (firmware_test.cpp): every
// real-time component of deltaest in float, configured with the paper's defaults, stepped over one
// sample of a recorded closed-loop run.
#pragma once

#include "deltaest/control/control_loop.hpp"

namespace firmware {

/// One recorded sample: the controller's inputs.
struct Inputs {
  float theta[3];     ///< encoder angles θ_m [rad]
  float dtheta[3];    ///< pseudo-measured joint velocity [rad/s]
  float accel[3];     ///< platform acceleration, gravity removed [m/s²]
  float theta_d[3];   ///< desired joint angles [rad]
  float tau_prev[3];  ///< the torque applied over the last interval [N·m]
};

/// The outputs compared between host and target, 3 values per channel.
enum Channel : int { kAkf, kAkfDecoupled, kLfdm, kAmb, kPdTorque, kLoopTorque, kLoopLambda, kChannels };
inline constexpr const char* kChannelNames[kChannels] = {
    "AKF zeta_hat", "AKF (decoupled) zeta_hat", "LFDM zeta_hat", "AMB zeta_hat",
    "PD torque", "control step torque", "control step lambda"};
struct Outputs {
  float value[kChannels][3];
};

struct Sample {
  Inputs in;
  Outputs out;
};

/// The components, each configured with the paper's defaults (Table 2 robot, T = 1 ms); the
/// control loop compensates with the full AKF's estimate.
struct Components {
  using V3 = deltaest::Vec3<float>;
  static constexpr float kDt = 1e-3f;

  deltaest::DeltaRobot<float> robot;
  deltaest::Akf<float> akf;
  deltaest::AkfDecoupled<float> akf_decoupled;
  deltaest::Lfdm<float> lfdm;
  deltaest::Amb<float> amb;
  deltaest::PdController<float> pd;
  deltaest::ControlLoop<float> loop;

  /// Start-up configuration; kOk or the first failure.
  deltaest::Status configure() noexcept {
    using deltaest::Status;
    const float inertia = robot.nominal_inertia();
    Status s = akf.configure(deltaest::AkfConfig<float>(), inertia, kDt);
    if (s == Status::kOk) s = akf_decoupled.configure(deltaest::AkfConfig<float>(), inertia, kDt);
    if (s == Status::kOk) s = lfdm.configure(deltaest::LfdmConfig<float>(), inertia, kDt);
    if (s == Status::kOk) s = amb.configure(robot);
    if (s == Status::kOk) s = pd.configure(deltaest::PdConfig<float>(), kDt);
    deltaest::ControlLoopConfig<float> control;
    control.compensation = deltaest::Compensation::kAkf;
    if (s == Status::kOk) s = loop.configure(robot, kDt, control);
    return s;
  }

  static V3 vec(const float (&v)[3]) noexcept { return V3(v[0], v[1], v[2]); }
  /// z = [θ_m; θ̇_m], filled entry by entry.
  static deltaest::MeasVec<float> measurement(const Inputs& in) noexcept {
    deltaest::MeasVec<float> z;
    for (int i = 0; i < 3; ++i) {
      z(i) = in.theta[i];
      z(3 + i) = in.dtheta[i];
    }
    return z;
  }
  static void put(const V3& v, float (&out)[3]) noexcept {
    for (int i = 0; i < 3; ++i) out[i] = v(i);
  }

  // One component each, so that the target can measure their stacks apart.
  deltaest::Status step_akf(const Inputs& in, Outputs& out) noexcept {
    const deltaest::Status s = akf.step(measurement(in), vec(in.tau_prev));
    put(akf.estimate(), out.value[kAkf]);
    return s;
  }
  deltaest::Status step_akf_decoupled(const Inputs& in, Outputs& out) noexcept {
    const deltaest::Status s = akf_decoupled.step(measurement(in), vec(in.tau_prev));
    put(akf_decoupled.estimate(), out.value[kAkfDecoupled]);
    return s;
  }
  deltaest::Status step_lfdm(const Inputs& in, Outputs& out) noexcept {
    const deltaest::Status s = lfdm.step(vec(in.dtheta), vec(in.tau_prev));
    put(lfdm.estimate(), out.value[kLfdm]);
    return s;
  }
  deltaest::Status step_amb(const Inputs& in, Outputs& out) noexcept {
    const deltaest::Status s = amb.step(vec(in.theta), vec(in.dtheta), vec(in.accel), vec(in.tau_prev));
    put(amb.estimate(), out.value[kAmb]);
    return s;
  }
  deltaest::Status step_pd(const Inputs& in, Outputs& out) noexcept {
    V3 tau = V3::Zero();
    const deltaest::Status s = pd.step(vec(in.theta_d) - vec(in.theta), tau);
    put(tau, out.value[kPdTorque]);
    return s;
  }
  deltaest::Status step_loop(const Inputs& in, Outputs& out) noexcept {
    deltaest::ControlInput<float> c;
    c.theta = vec(in.theta);
    c.dtheta = vec(in.dtheta);
    c.accel = vec(in.accel);
    c.theta_d = vec(in.theta_d);
    V3 tau = V3::Zero();
    const deltaest::Status s = loop.step(c, tau);
    put(tau, out.value[kLoopTorque]);
    put(loop.lambda(), out.value[kLoopLambda]);
    return s;
  }
};

}  // namespace firmware
