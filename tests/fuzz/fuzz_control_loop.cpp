// fuzz_control_loop.cpp — ControlLoop::configure with a fuzzed robot, T, compensation, AKF
// variant and every part's tuning, then ControlLoop::step on arbitrary measurements, set points
// and external estimates (tests/fuzz/fuzz_input.hpp: the contract).
//
// ControlLoop::step runs its parts one after the other (AKF, LFDM, AMB, PD, compensation) and
// stops at the first that fails; its documented contract is that τ and the applied-torque
// memory are then unchanged, and so is the part that failed and every part after it (the parts
// before it have taken their step, each under its own contract, fuzzed alone). Checked per call:
// kOk gives a finite torque, the applied-torque memory equal to it, finite estimates and a valid
// AKF state; any other status leaves τ and the applied torque bit-identical, names the failed
// stage, and leaves that part and the ones after it bit-identical; the AKF variant not in use
// never moves.
#include <cstring>

#include "fuzz_input.hpp"

namespace deltaest::fuzz {

/// The parts of the loop in the order step() runs them, as failed_stage() names them.
constexpr const char* kStages[] = {"AKF", "LFDM", "AMB", "PD controller", "compensated torque"};

int stage_index(const char* name) {
  for (int i = 0; i < 5; ++i) {
    if (std::strcmp(name, kStages[i]) == 0) return i;
  }
  return -1;
}

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  ControlLoop<Scalar> loop;
  const DeltaRobot<Scalar> model = robot<Scalar>(in);
  const Scalar dt = in.dt<Scalar>();
  ControlLoopConfig<Scalar> config;
  config.compensation = static_cast<Compensation>(in.byte() % 5);
  config.akf_decoupled = in.flag();
  config.akf = in.akf_config<Scalar>();
  config.lfdm = in.lfdm_config<Scalar>();
  config.pd = in.pd_config<Scalar>();
  config.gain = in.gain_config<Scalar>();
  configured(loop, ControlLoop<Scalar>::validate(dt, config).ok(),
             [&] { return loop.configure(model, dt, config); });
  const bool decoupled = loop.config().akf_decoupled;

  for (int calls = 0; calls < 128 && !in.exhausted(); ++calls) {
    ControlInput<Scalar> u;
    u.theta = in.vec3<Scalar>(0.5, 2.0);
    u.dtheta = in.vec3<Scalar>(0.0, 20.0);
    u.accel = in.vec3<Scalar>(0.0, 50.0);
    u.theta_d = in.vec3<Scalar>(0.5, 2.0);
    u.zeta_external = in.vec3<Scalar>(0.0, 5.0);
    V3 tau = in.vec3<Scalar>(0.0, 1.0);
    const Snapshot<V3, V3> torques_before(tau, loop.applied_torque());
    const Snapshot<Akf<Scalar>> akf_before(loop.akf());
    const Snapshot<AkfDecoupled<Scalar>> akf_decoupled_before(loop.akf_decoupled());
    const Snapshot<Lfdm<Scalar>> lfdm_before(loop.lfdm());
    const Snapshot<Amb<Scalar>> amb_before(loop.amb());
    const Snapshot<PdController<Scalar>> pd_before(loop.pd());

    const Status s = loop.step(u, tau);
    FUZZ_CHECK(known(s));
    FUZZ_CHECK(decoupled ? akf_before.unchanged(loop.akf())
                         : akf_decoupled_before.unchanged(loop.akf_decoupled()));
    if (s == Status::kOk) {
      FUZZ_CHECK(tau.allFinite() && loop.applied_torque() == tau && *loop.failed_stage() == '\0');
      FUZZ_CHECK(loop.akf_estimate().allFinite() && loop.lfdm_estimate().allFinite() &&
                 loop.amb_estimate().allFinite() && loop.lambda().allFinite());
      FUZZ_CHECK(decoupled ? akf_state_ok(loop.akf_decoupled()) : akf_state_ok(loop.akf()));
      continue;
    }
    FUZZ_CHECK(torques_before.unchanged(tau, loop.applied_torque()));
    const int stage = stage_index(loop.failed_stage());
    FUZZ_CHECK(stage >= 0);
    if (stage <= 0) {
      FUZZ_CHECK(decoupled ? akf_decoupled_before.unchanged(loop.akf_decoupled())
                           : akf_before.unchanged(loop.akf()));
    }
    if (stage <= 1) FUZZ_CHECK(lfdm_before.unchanged(loop.lfdm()));
    if (stage <= 2) FUZZ_CHECK(amb_before.unchanged(loop.amb()));
    if (stage <= 3) FUZZ_CHECK(pd_before.unchanged(loop.pd()));
    // A non-finite measurement or set point is refused, never used.
    if (!(u.theta.allFinite() && u.dtheta.allFinite())) FUZZ_CHECK(stage == 0);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
