// fuzz_eso.cpp — Eso::configure with fuzzed bandwidths ω_o, Ī and T, then Eso::step on arbitrary
// angles and torques (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  Eso<Scalar> eso = configured_from<Eso<Scalar>>(
      std::tuple{in.eso_config<Scalar>(), in.inertia<Scalar>(), in.dt<Scalar>()});
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    const V3 tau = in.vec3<Scalar>(0.0, 5.0);
    checked(
        theta.allFinite() && tau.allFinite(), [&] { return eso.step(theta, tau); },
        [&] {
          const auto s = eso.state();
          return s.started && s.theta.allFinite() && s.dtheta.allFinite() &&
                 s.estimate.allFinite() && s.estimate == eso.estimate();
        },
        eso);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
