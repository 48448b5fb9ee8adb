// fuzz_fk.cpp — DeltaRobot::fk on arbitrary joint angles (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  const DeltaRobot<Scalar> robot(in.robot_params<Scalar>());
  const Snapshot<DeltaRobot<Scalar>> robot_before(robot);
  while (!in.exhausted()) {
    const Vec3<Scalar> theta = in.vec3<Scalar>(0.5, 2.0);
    Vec3<Scalar> p = in.vec3<Scalar>(0.0, 1.0);
    const Snapshot<Vec3<Scalar>> p_before(p);
    const Status s = robot.fk(theta, p);
    FUZZ_CHECK(known(s));
    FUZZ_CHECK(robot_before.unchanged(robot));
    if (s == Status::kOk) {
      FUZZ_CHECK(p.allFinite());
      FUZZ_CHECK(p.z() < Scalar(0));  // the working branch: platform below the base
    } else {
      FUZZ_CHECK(p_before.unchanged(p));
    }
    if (!theta.allFinite()) FUZZ_CHECK(s == Status::kNonFiniteInput);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
