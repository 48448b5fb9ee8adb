// fuzz_jacobian.cpp — DeltaRobot::jacobian, and the dynamics terms built on it alone
// (mass_matrix, gravity), on arbitrary joint angles (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using M3 = Mat3<Scalar>;
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot = fuzz::robot<Scalar>(in);
  while (!in.exhausted()) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    M3 J = M3::Constant(in.number<Scalar>(0.0, 1.0));
    M3 M = M3::Constant(in.number<Scalar>(0.0, 1.0));
    V3 G = in.vec3<Scalar>(0.0, 1.0);
    const bool finite = theta.allFinite();
    const Status sj = checked(
        finite, [&] { return robot.jacobian(theta, J); }, [&] { return J.allFinite(); }, robot, J);
    // (m_p + m_b) JᵀJ + Ī I: symmetric to rounding (the product is not formed symmetrically).
    const auto symmetric = [&] {
      const Scalar eps = std::numeric_limits<Scalar>::epsilon();
      return (M - M.transpose()).cwiseAbs().maxCoeff() <= 16 * eps * M.cwiseAbs().maxCoeff();
    };
    const Status sm = checked(
        finite, [&] { return robot.mass_matrix(theta, M); },
        [&] { return M.allFinite() && symmetric(); }, robot, M);
    const Status sg = checked(
        finite, [&] { return robot.gravity(theta, G); }, [&] { return G.allFinite(); }, robot, G);
    FUZZ_CHECK(sj == Status::kOk || (sm == sj && sg == sj));  // M and G are built from J
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
