// footprint.cpp — one small image per component, for the size table of docs/embedded.md
// (target `footprint`): DELTAEST_FOOTPRINT_PART selects what the image configures at start-up and
// steps once, on inputs the compiler cannot see (volatile), its state in static storage.
//   0 nothing (the baseline: startup code and this harness)   4 AMB (with the robot model)
//   1 AKF                                                     5 PD controller
//   2 AKF, decoupled                                          6 the whole control step
//   3 LFDM                                                      (ControlLoop: all of the above)
#include "deltaest/control/control_loop.hpp"
#include "semihosting.hpp"

#ifndef DELTAEST_FOOTPRINT_PART
#error "define DELTAEST_FOOTPRINT_PART"
#endif

namespace {

using V3 = deltaest::Vec3<float>;
using deltaest::Status;
constexpr float kDt = 1e-3f;
constexpr float kInertia = 4.0258e-3f;  // Ī of the Table 2 robot [kg·m²]

volatile float g_in[4][3];
volatile float g_out[3];

V3 input(int i) noexcept { return V3(float(g_in[i][0]), float(g_in[i][1]), float(g_in[i][2])); }
int output(Status s, const V3& v) noexcept {
  for (int i = 0; i < 3; ++i) g_out[i] = v(i);
  return s == Status::kOk ? 0 : 1;
}

#if DELTAEST_FOOTPRINT_PART == 1
deltaest::Akf<float> component;
#elif DELTAEST_FOOTPRINT_PART == 2
deltaest::AkfDecoupled<float> component;
#elif DELTAEST_FOOTPRINT_PART == 3
deltaest::Lfdm<float> component;
#elif DELTAEST_FOOTPRINT_PART == 4
deltaest::Amb<float> component;
#elif DELTAEST_FOOTPRINT_PART == 5
deltaest::PdController<float> component;
#elif DELTAEST_FOOTPRINT_PART == 6
deltaest::ControlLoop<float> component;
#endif

}  // namespace

extern "C" int firmware_main() {
#if DELTAEST_FOOTPRINT_PART == 0
  return output(Status::kOk, input(0) + input(1));
#elif DELTAEST_FOOTPRINT_PART == 1 || DELTAEST_FOOTPRINT_PART == 2
  if (component.configure(deltaest::AkfConfig<float>(), kInertia, kDt) != Status::kOk) return 2;
  deltaest::MeasVec<float> z;
  z << input(0), input(1);
  const Status s = component.step(z, input(2));
  return output(s, component.estimate());
#elif DELTAEST_FOOTPRINT_PART == 3
  if (component.configure(deltaest::LfdmConfig<float>(), kInertia, kDt) != Status::kOk) return 2;
  const Status s = component.step(input(1), input(2));
  return output(s, component.estimate());
#elif DELTAEST_FOOTPRINT_PART == 4
  if (component.configure(deltaest::DeltaRobot<float>()) != Status::kOk) return 2;
  const Status s = component.step(input(0), input(1), input(3), input(2));
  return output(s, component.estimate());
#elif DELTAEST_FOOTPRINT_PART == 5
  if (component.configure(deltaest::PdConfig<float>(), kDt) != Status::kOk) return 2;
  V3 tau;
  const Status s = component.step(input(0) - input(1), tau);
  return output(s, tau);
#elif DELTAEST_FOOTPRINT_PART == 6
  deltaest::ControlLoopConfig<float> config;
  config.compensation = deltaest::Compensation::kAkf;
  if (component.configure(deltaest::DeltaRobot<float>(), kDt, config) != Status::kOk) return 2;
  deltaest::ControlInput<float> in;
  in.theta = input(0);
  in.dtheta = input(1);
  in.accel = input(3);
  in.theta_d = input(2);
  V3 tau;
  const Status s = component.step(in, tau);
  return output(s, tau);
#endif
}
