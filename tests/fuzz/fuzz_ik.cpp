// fuzz_ik.cpp — DeltaRobot::ik on arbitrary positions (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  const DeltaRobot<Scalar> robot = fuzz::robot<Scalar>(in);
  while (!in.exhausted()) {
    Vec3<Scalar> p;
    p.x() = in.number<Scalar>(0.0, 0.6);
    p.y() = in.number<Scalar>(0.0, 0.6);
    p.z() = in.number<Scalar>(-0.4, 0.6);
    Vec3<Scalar> theta = in.vec3<Scalar>(0.0, 1.0);
    checked(
        p.allFinite(), [&] { return robot.ik(p, theta); }, [&] { return theta.allFinite(); },
        robot, theta);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
