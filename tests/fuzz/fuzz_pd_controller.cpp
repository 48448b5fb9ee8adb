// fuzz_pd_controller.cpp — PdController::configure with fuzzed gains and T, then
// PdController::step on arbitrary tracking errors (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  PdController<Scalar> pd =
      configured_from<PdController<Scalar>>(std::tuple{in.pd_config<Scalar>(), in.dt<Scalar>()});
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const V3 e = in.vec3<Scalar>(0.0, 1.0);
    V3 tau = in.vec3<Scalar>(0.0, 1.0);
    checked(
        e.allFinite(), [&] { return pd.step(e, tau); },
        [&] {
          const auto s = pd.state();
          return tau.allFinite() && s.d.allFinite() && s.e_prev == e && s.started;
        },
        pd, tau);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
