// fuzz_akf.cpp — Akf (or, built as fuzz_akf_decoupled with DELTAEST_FUZZ_AKF_DECOUPLED,
// AkfDecoupled): configure() with a fuzzed tuning, Ī and T, then up to 256 calls of step() and
// predict() (one in four: a dropped sample), interleaved as the input chooses
// (tests/fuzz/fuzz_input.hpp: the contract; akf_state_ok: what a kOk call leaves).
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

template <typename Scalar>
void run(Input& in) {
#if defined(DELTAEST_FUZZ_AKF_DECOUPLED)
  using Filter = AkfDecoupled<Scalar>;
#else
  using Filter = Akf<Scalar>;
#endif
  Filter filter = configured_from<Filter>(
      std::tuple{in.akf_config<Scalar>(), in.inertia<Scalar>(), in.dt<Scalar>()});
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const bool predict = in.byte() % 4 == 0;
    MeasVec<Scalar> z;
    z.template head<kJoints>() = in.vec3<Scalar>(0.5, 2.0);
    z.template tail<kJoints>() = in.vec3<Scalar>(0.0, 20.0);
    const Vec3<Scalar> u = in.vec3<Scalar>(0.0, 5.0);
    const double scale = rounding_scale(filter);
    const std::int64_t guarded = filter.guarded_samples();
    checked(
        u.allFinite() && (predict || z.allFinite()),
        [&] { return predict ? filter.predict(u) : filter.step(z, u); },
        [&] {
          // The guard counts accepted steps only, at most one per step.
          const std::int64_t added = filter.guarded_samples() - guarded;
          return akf_state_ok(filter, scale) && added >= 0 && added <= (predict ? 0 : 1);
        },
        filter);
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
