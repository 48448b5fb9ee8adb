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
  // Whether every accepted sample so far had a positive definite R(k), so that P must be
  // positive semi-definite (once an indefinite R(k) has made P indefinite, it may stay so).
  bool definite = true;
  for (int calls = 0; calls < 256 && !in.exhausted(); ++calls) {
    const bool predict = in.byte() % 4 == 0;
    MeasVec<Scalar> z;
    z.template head<kJoints>() = in.vec3<Scalar>(0.5, 2.0);
    z.template tail<kJoints>() = in.vec3<Scalar>(0.0, 20.0);
    const Vec3<Scalar> u = in.vec3<Scalar>(0.0, 5.0);
#if defined(DELTAEST_FUZZ_AKF_DECOUPLED)
    constexpr bool decoupled = true;
#else
    constexpr bool decoupled = false;
#endif
    const double scale = rounding_scale(filter);
    const bool r_pd =
        definite && (predict || r_update_positive_definite(filter, z, u, decoupled));
    const Status s = checked(
        u.allFinite() && (predict || z.allFinite()),
        [&] { return predict ? filter.predict(u) : filter.step(z, u); },
        [&] { return akf_state_ok(filter, scale, r_pd); }, filter);
    if (s == Status::kOk) definite = r_pd;
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
