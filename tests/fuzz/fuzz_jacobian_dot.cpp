// fuzz_jacobian_dot.cpp — DeltaRobot::jacobian_dot, and kinematics() and coriolis() that share
// its path, on arbitrary (θ, θ̇) (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using M3 = Mat3<Scalar>;
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot = fuzz::robot<Scalar>(in);
  while (!in.exhausted()) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    M3 Jdot = M3::Constant(in.number<Scalar>(0.0, 1.0));
    M3 C = M3::Constant(in.number<Scalar>(0.0, 1.0));
    KinematicsData<Scalar> kin;
    kin.p = in.vec3<Scalar>(0.0, 1.0);
    kin.J = M3::Constant(in.number<Scalar>(0.0, 1.0));
    kin.Jdot = M3::Constant(in.number<Scalar>(0.0, 1.0));
    const bool finite = theta.allFinite() && dtheta.allFinite();
    const Status sd = checked(
        finite, [&] { return robot.jacobian_dot(theta, dtheta, Jdot); },
        [&] { return Jdot.allFinite(); }, robot, Jdot);
    const Status sk = checked(
        finite, [&] { return robot.kinematics(theta, dtheta, kin); },
        [&] {  // one path, the same numbers
          return kin.p.allFinite() && kin.J.allFinite() && kin.Jdot.allFinite() && kin.Jdot == Jdot;
        },
        robot, kin);
    const Status sc = checked(
        finite, [&] { return robot.coriolis(theta, dtheta, C); }, [&] { return C.allFinite(); },
        robot, C);
    FUZZ_CHECK(sk == sd && (sd == Status::kOk || sc == sd));  // the same kinematics first
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
