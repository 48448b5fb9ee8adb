// fuzz_forward_dynamics.cpp — DeltaRobot::forward_dynamics (all three overloads: friction-free,
// with friction, with friction and the kinematics) and Friction::torque, on arbitrary (θ, θ̇, τ)
// (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot(in.robot_params<Scalar>());
  const Friction<Scalar> friction;
  const Snapshot<DeltaRobot<Scalar>> robot_before(robot);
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
    const Snapshot<V3> ddtheta_before(ddtheta);
    const Snapshot<KinematicsData<Scalar>> kin_before(kin);

    Status s;
    const int overload = in.byte() % 3;  // 2: the one that also returns the kinematics
    switch (overload) {
      case 0: s = robot.forward_dynamics(theta, dtheta, tau, ddtheta); break;
      case 1: s = robot.forward_dynamics(theta, dtheta, tau, friction, ddtheta); break;
      default: s = robot.forward_dynamics(theta, dtheta, tau, &friction, ddtheta, kin); break;
    }
    FUZZ_CHECK(known(s));
    if (s == Status::kOk) {
      FUZZ_CHECK(ddtheta.allFinite());
      if (overload == 2) {
        FUZZ_CHECK(kin.p.allFinite() && kin.J.allFinite() && kin.Jdot.allFinite());
      }
    } else {
      FUZZ_CHECK(ddtheta_before.unchanged(ddtheta));
    }
    if (s != Status::kOk || overload != 2) FUZZ_CHECK(kin_before.unchanged(kin));
    if (!theta.allFinite() || !dtheta.allFinite() || !tau.allFinite()) {
      FUZZ_CHECK(s == Status::kNonFiniteInput);
    }
    // Friction has no status: finite velocities give a finite torque (tanh and a product).
    const V3 tf = friction.torque(dtheta);
    if (dtheta.allFinite()) FUZZ_CHECK(tf.allFinite());
    FUZZ_CHECK(robot_before.unchanged(robot));
    FUZZ_CHECK(friction_before.unchanged(friction));
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
