// fuzz_ik.cpp — DeltaRobot::ik on arbitrary positions (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  const DeltaRobot<Scalar> robot(in.robot_params<Scalar>());
  const Snapshot<DeltaRobot<Scalar>> robot_before(robot);
  while (!in.exhausted()) {
    Vec3<Scalar> p;
    p.x() = in.number<Scalar>(0.0, 0.6);
    p.y() = in.number<Scalar>(0.0, 0.6);
    p.z() = in.number<Scalar>(-0.4, 0.6);
    Vec3<Scalar> theta = in.vec3<Scalar>(0.0, 1.0);
    const Snapshot<Vec3<Scalar>> theta_before(theta);
    const Status s = robot.ik(p, theta);
    FUZZ_CHECK(known(s));
    FUZZ_CHECK(robot_before.unchanged(robot));
    if (s == Status::kOk) {
      FUZZ_CHECK(theta.allFinite());
    } else {
      FUZZ_CHECK(theta_before.unchanged(theta));
    }
    if (!p.allFinite()) FUZZ_CHECK(s == Status::kNonFiniteInput);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
