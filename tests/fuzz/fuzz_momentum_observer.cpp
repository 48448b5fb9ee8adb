// fuzz_momentum_observer.cpp — MomentumObserver::configure with fuzzed gains K_O, T and robot,
// then MomentumObserver::step on arbitrary (θ, θ̇, τ), which reach the model's singular and
// unreachable poses too (tests/fuzz/fuzz_input.hpp: the contract).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> model = robot<Scalar>(in);
  const MomentumObserverConfig<Scalar> config = in.momentum_config<Scalar>();
  const Scalar dt = in.dt<Scalar>();
  MomentumObserver<Scalar> observer;
  configured(observer, MomentumObserver<Scalar>::validate(config, dt).ok(),
             [&] { return observer.configure(config, model, dt); });
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const V3 theta = in.vec3<Scalar>(0.5, 2.0);
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    const V3 tau = in.vec3<Scalar>(0.0, 5.0);
    checked(
        theta.allFinite() && dtheta.allFinite() && tau.allFinite(),
        [&] { return observer.step(theta, dtheta, tau); },
        [&] {
          const auto s = observer.state();
          return s.started && s.residual.allFinite() && s.momentum.allFinite() &&
                 s.beta.allFinite() && s.estimate.allFinite() &&
                 s.estimate == observer.estimate();
        },
        observer);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
