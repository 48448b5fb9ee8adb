// fuzz_lfdm.cpp — Lfdm::configure with a fuzzed σ, Ī and T, then Lfdm::step on arbitrary
// velocities and torques (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  Lfdm<Scalar> lfdm = configured_from<Lfdm<Scalar>>(
      std::tuple{in.lfdm_config<Scalar>(), in.inertia<Scalar>(), in.dt<Scalar>()});
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    const V3 tau = in.vec3<Scalar>(0.0, 5.0);
    checked(
        dtheta.allFinite() && tau.allFinite(), [&] { return lfdm.step(dtheta, tau); },
        [&] {
          const auto s = lfdm.state();
          return s.y_tau.allFinite() && s.y_v.allFinite() && s.v_prev.allFinite() &&
                 s.estimate.allFinite() && s.estimate == lfdm.estimate();
        },
        lfdm);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
