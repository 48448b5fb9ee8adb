// fuzz_jacobian_dot.cpp — DeltaRobot::jacobian_dot, and kinematics() and coriolis() that share
// its path, on arbitrary (θ, θ̇) (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using M3 = Mat3<Scalar>;
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot(in.robot_params<Scalar>());
  const Snapshot<DeltaRobot<Scalar>> robot_before(robot);
  while (!in.exhausted()) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    M3 Jdot = M3::Constant(in.number<Scalar>(0.0, 1.0));
    M3 C = M3::Constant(in.number<Scalar>(0.0, 1.0));
    KinematicsData<Scalar> kin;
    kin.p = in.vec3<Scalar>(0.0, 1.0);
    kin.J = M3::Constant(in.number<Scalar>(0.0, 1.0));
    kin.Jdot = M3::Constant(in.number<Scalar>(0.0, 1.0));
    const Snapshot<M3> Jdot_before(Jdot), C_before(C);
    const Snapshot<KinematicsData<Scalar>> kin_before(kin);

    const Status sd = robot.jacobian_dot(theta, dtheta, Jdot);
    FUZZ_CHECK(known(sd));
    if (sd == Status::kOk) {
      FUZZ_CHECK(Jdot.allFinite());
    } else {
      FUZZ_CHECK(Jdot_before.unchanged(Jdot));
    }
    const Status sk = robot.kinematics(theta, dtheta, kin);
    FUZZ_CHECK(sk == sd);
    if (sk == Status::kOk) {
      FUZZ_CHECK(kin.p.allFinite() && kin.J.allFinite() && kin.Jdot.allFinite());
      FUZZ_CHECK(kin.Jdot == Jdot);  // one path, the same numbers
    } else {
      FUZZ_CHECK(kin_before.unchanged(kin));
    }
    const Status sc = robot.coriolis(theta, dtheta, C);
    FUZZ_CHECK(known(sc));
    if (sc == Status::kOk) {
      FUZZ_CHECK(C.allFinite());
    } else {
      FUZZ_CHECK(C_before.unchanged(C));
    }
    FUZZ_CHECK(robot_before.unchanged(robot));
    if (!theta.allFinite() || !dtheta.allFinite()) FUZZ_CHECK(sd == Status::kNonFiniteInput);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
