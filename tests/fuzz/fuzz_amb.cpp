// fuzz_amb.cpp — Amb::step on arbitrary (θ, θ̇, a, τ), for the Table 2 robot or a perturbed
// geometry (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  Amb<Scalar> amb;
  const DeltaRobot<Scalar> model = robot<Scalar>(in);
  configured(amb, true, [&] { return amb.configure(model); });
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    const V3 accel = in.vec3<Scalar>(0.0, 50.0);
    const V3 tau = in.vec3<Scalar>(0.0, 5.0);
    checked(
        theta.allFinite() && dtheta.allFinite() && accel.allFinite() && tau.allFinite(),
        [&] { return amb.step(theta, dtheta, accel, tau); },
        [&] { return amb.estimate().allFinite(); }, amb);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
