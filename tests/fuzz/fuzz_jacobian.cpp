// fuzz_jacobian.cpp — DeltaRobot::jacobian, and the dynamics terms built on it alone
// (mass_matrix, gravity), on arbitrary joint angles (tests/fuzz/fuzz_input.hpp: the contract).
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
    M3 J = M3::Constant(in.number<Scalar>(0.0, 1.0));
    M3 M = M3::Constant(in.number<Scalar>(0.0, 1.0));
    V3 G = in.vec3<Scalar>(0.0, 1.0);
    const Snapshot<M3> J_before(J), M_before(M);
    const Snapshot<V3> G_before(G);

    const Status sj = robot.jacobian(theta, J);
    FUZZ_CHECK(known(sj));
    if (sj == Status::kOk) {
      FUZZ_CHECK(J.allFinite());
    } else {
      FUZZ_CHECK(J_before.unchanged(J));
    }
    const Status sm = robot.mass_matrix(theta, M);
    FUZZ_CHECK(sm == sj);  // M is built from J alone
    if (sm == Status::kOk) {
      FUZZ_CHECK(M.allFinite());
      // (m_p + m_b) JᵀJ + Ī I: symmetric to rounding (the product is not formed symmetrically).
      const Scalar eps = std::numeric_limits<Scalar>::epsilon();
      FUZZ_CHECK((M - M.transpose()).cwiseAbs().maxCoeff() <= 16 * eps * M.cwiseAbs().maxCoeff());
    } else {
      FUZZ_CHECK(M_before.unchanged(M));
    }
    const Status sg = robot.gravity(theta, G);
    FUZZ_CHECK(sg == sj);
    if (sg == Status::kOk) {
      FUZZ_CHECK(G.allFinite());
    } else {
      FUZZ_CHECK(G_before.unchanged(G));
    }
    FUZZ_CHECK(robot_before.unchanged(robot));
    if (!theta.allFinite()) FUZZ_CHECK(sj == Status::kNonFiniteInput);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
