// fuzz_momentum_observer.cpp — MomentumObserver::configure with fuzzed gains K_O, T and robot,
// then MomentumObserver::step on arbitrary (θ, θ̇, τ), which reach the model's singular and
// unreachable poses too; and the same observer on the caller's model, MomentumObserverN<S, 3>,
// on arbitrary θ̇, τ, M, C and G: M symmetrised (and made positive definite) or not, by a flag,
// so that every status is reached (tests/fuzz/fuzz_input.hpp: the contract).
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
  using Model = MomentumObserverN<Scalar, kJoints>;
  using M3 = typename Model::JMat;
  Model generic;
  const Scalar inertia = in.inertia<Scalar>();
  configured(generic, Model::validate(config, inertia, dt).ok(),
             [&] { return generic.configure(config, inertia, dt); });
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const V3 dtheta = in.vec3<Scalar>(0.0, 20.0);
    const V3 tau = in.vec3<Scalar>(0.0, 5.0);
    M3 M, C;
    for (int j = 0; j < kJoints; ++j) {
      M.col(j) = in.vec3<Scalar>(0.0, 0.1);
      C.col(j) = in.vec3<Scalar>(0.0, 1.0);
    }
    if (in.flag()) M = (M * M.transpose()).eval() + M3::Identity() * inertia;  // SPD (or not finite)
    const V3 G = in.vec3<Scalar>(0.0, 5.0);
    const bool products = in.flag();
    const V3 c_dtheta = C * dtheta, ct_dtheta = C.transpose() * dtheta;  // may overflow
    const bool finite = dtheta.allFinite() && tau.allFinite() && M.allFinite() && G.allFinite() &&
                        (products ? c_dtheta.allFinite() && ct_dtheta.allFinite() : C.allFinite());
    checked(
        finite,
        [&] {
          return products ? generic.step_products(dtheta, tau, M, c_dtheta, ct_dtheta, G)
                          : generic.step(dtheta, tau, M, C, G);
        },
        [&] {
          const auto s = generic.state();
          return s.started && s.residual.allFinite() && s.momentum.allFinite() &&
                 s.beta.allFinite() && s.estimate.allFinite() &&
                 s.estimate == generic.estimate();
        },
        generic);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
