// fuzz_fk.cpp — DeltaRobot::fk on arbitrary joint angles (tests/fuzz/fuzz_input.hpp: the
// contract); a kOk position is also on the working branch, below the base.
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  const DeltaRobot<Scalar> robot = fuzz::robot<Scalar>(in);
  while (!in.exhausted()) {
    const Vec3<Scalar> theta = in.vec3<Scalar>(0.5, 2.0);
    Vec3<Scalar> p = in.vec3<Scalar>(0.0, 1.0);
    checked(
        theta.allFinite(), [&] { return robot.fk(theta, p); },
        [&] { return p.allFinite() && p.z() < Scalar(0); }, robot, p);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
