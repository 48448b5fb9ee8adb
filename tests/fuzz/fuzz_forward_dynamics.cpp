// fuzz_forward_dynamics.cpp — DeltaRobot::forward_dynamics (all three overloads: friction-free,
// with friction, with friction and the kinematics) and Friction::torque, on arbitrary (θ, θ̇, τ)
// (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot = fuzz::robot<Scalar>(in);
  const Friction<Scalar> friction;
  const Snapshot<Friction<Scalar>> friction_before(friction);
  while (!in.exhausted()) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    const V3 tau = in.vec3<Scalar>(0.0, 5.0);
    V3 ddtheta = in.vec3<Scalar>(0.0, 1.0);
    KinematicsData<Scalar> kin;
    kin.p = in.vec3<Scalar>(0.0, 1.0);
    kin.J.setConstant(in.number<Scalar>(0.0, 1.0));
    kin.Jdot.setConstant(in.number<Scalar>(0.0, 1.0));
    const bool finite = theta.allFinite() && dtheta.allFinite() && tau.allFinite();
    switch (in.byte() % 3) {
      case 0:
        checked(
            finite, [&] { return robot.forward_dynamics(theta, dtheta, tau, ddtheta); },
            [&] { return ddtheta.allFinite(); }, robot, ddtheta);
        break;
      case 1:
        checked(
            finite, [&] { return robot.forward_dynamics(theta, dtheta, tau, friction, ddtheta); },
            [&] { return ddtheta.allFinite(); }, robot, ddtheta);
        break;
      default:
        checked(
            finite,
            [&] { return robot.forward_dynamics(theta, dtheta, tau, &friction, ddtheta, kin); },
            [&] {
              return ddtheta.allFinite() && kin.p.allFinite() && kin.J.allFinite() &&
                     kin.Jdot.allFinite();
            },
            robot, ddtheta, kin);
        break;
    }
    // Friction has no status: finite velocities give a finite torque (tanh and a product).
    const V3 tf = friction.torque(dtheta);
    if (dtheta.allFinite()) FUZZ_CHECK(tf.allFinite());
    FUZZ_CHECK(friction_before.unchanged(friction));
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
