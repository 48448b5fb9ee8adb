// fuzz_model_aided_akf.cpp — ModelAidedAkf::configure with a fuzzed AKF tuning, robot, T and
// (one input in two) friction model, then ModelAidedAkf::step on arbitrary measurements and
// torques, which reach the model's singular and unreachable poses too (tests/fuzz/fuzz_input.hpp:
// the contract; akf_state_ok: what a kOk call leaves in the inner AKF, P positive semi-definite
// with or without adaptation).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
  const AkfConfig<Scalar> config = in.akf_config<Scalar>();
  const DeltaRobot<Scalar> model = robot<Scalar>(in);
  const Scalar dt = in.dt<Scalar>();
  Friction<Scalar> friction;
  const bool with_friction = in.flag();
  if (with_friction) {
    const FrictionParams<Scalar> p = in.friction_params<Scalar>();
    configured(friction, p.validate().ok(), [&] { return friction.configure(p); });
  }
  ModelAidedAkf<Scalar> filter;
  const Friction<Scalar>* model_friction = with_friction ? &friction : nullptr;
  configured(filter, ModelAidedAkf<Scalar>::validate(config, model, dt).ok(),
             [&] { return filter.configure(config, model, dt, model_friction); });
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    MeasVec<Scalar> z;
    z.template head<kJoints>() = in.vec3<Scalar>(0.5, 2.0);
    z.template tail<kJoints>() = in.vec3<Scalar>(0.0, 20.0);
    const Vec3<Scalar> u = in.vec3<Scalar>(0.0, 5.0);
    const double scale = rounding_scale(filter.akf());
    checked(
        z.allFinite() && u.allFinite(), [&] { return filter.step(z, u); },
        [&] {
          const auto s = filter.state();
          return akf_state_ok(filter.akf(), scale) && s.w.allFinite() && s.n.allFinite() &&
                 s.model_part.allFinite() && s.estimate.allFinite() &&
                 s.estimate == filter.estimate();
        },
        filter);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
