// fuzz_control_loop.cpp — ControlLoop::configure with a fuzzed robot, T, compensation, AKF
// variant, fade length, torque limit and every part's tuning, then ControlLoop::step on arbitrary
// measurements, set points, external estimates and missing samples (tests/fuzz/fuzz_input.hpp:
// the contract).
//
// The loop's own contract (the fault policy of docs/realtime.md): a missing or non-finite
// measurement makes the AKF predict only and the LFDM and AMB hold; an estimator whose step fails
// is failed from then on and never moves again. Checked per call: kOk gives a finite τ within
// the torque limit, equal to the applied-torque memory; an estimator that is held (LFDM, AMB) or
// failed is bit-identical to before the call; one that is not failed has a finite estimate (and,
// for the AKF in use, a valid state); the AKF variant not in use never moves. kNonFiniteInput
// comes exactly for a non-finite θ_d, or ζ_external under kExternal, and leaves the whole loop
// bit-identical; kNumericalFailure (an overflowing PD torque) leaves τ, the applied torque and
// the PD controller bit-identical.
#include "fuzz_input.hpp"

namespace deltaest::fuzz {

/// What the loop's accessors show beside its parts, to compare before and after a call.
template <typename Scalar>
struct LoopState {
  explicit LoopState(const ControlLoop<Scalar>& loop)
      : applied(loop.applied_torque()),
        lambda(loop.lambda()),
        weight(loop.compensation_weight()),
        samples(loop.samples()) {
    for (int i = 0; i < kEstimators; ++i) {
      health[i] = loop.health(Estimator(i));
      failure[i] = loop.failure(Estimator(i));
      failed_at[i] = loop.failed_at(Estimator(i));
    }
  }
  bool operator==(const LoopState& o) const {
    bool same = Snapshot<Vec3<Scalar>, Vec3<Scalar>, Scalar>(applied, lambda, weight)
                    .unchanged(o.applied, o.lambda, o.weight) &&
                samples == o.samples;
    for (int i = 0; i < kEstimators; ++i) {
      same = same && health[i] == o.health[i] && failure[i] == o.failure[i] &&
             failed_at[i] == o.failed_at[i];
    }
    return same;
  }

  Vec3<Scalar> applied, lambda;
  Scalar weight;
  std::int64_t samples;
  Health health[kEstimators];
  Status failure[kEstimators];
  std::int64_t failed_at[kEstimators];
};

template <typename Scalar>
void run(Input& in) {
  using V3 = Vec3<Scalar>;
  ControlLoop<Scalar> loop;
  const DeltaRobot<Scalar> model = robot<Scalar>(in);
  const Scalar dt = in.dt<Scalar>();
  ControlLoopConfig<Scalar> config;
  config.compensation = static_cast<Compensation>(in.byte() % 8);
  config.observers = unsigned(in.byte()) & kObserverBits;  // the baselines, some or none
  config.akf_decoupled = in.flag();
  config.akf = in.akf_config<Scalar>();
  config.lfdm = in.lfdm_config<Scalar>();
  config.pd = in.pd_config<Scalar>();
  config.gain = in.gain_config<Scalar>();
  config.fade_samples = int(in.byte()) - 8;  // −8 … 247, so also invalid
  if (in.flag()) config.torque_limit = in.vec3<Scalar>(5.0, 5.0);
  configured(loop, ControlLoop<Scalar>::validate(dt, config).ok(),
             [&] { return loop.configure(model, dt, config); });
  const bool decoupled = loop.config().akf_decoupled;
  const bool external = loop.config().compensation == Compensation::kExternal;
  const V3 limit = loop.config().torque_limit;

  for (int calls = 0; calls < 128 && !in.exhausted(); ++calls) {
    ControlInput<Scalar> u;
    u.valid = in.byte() % 8 != 0;  // one sample in eight missing as a whole
    u.theta = in.vec3<Scalar>(0.5, 2.0);
    u.dtheta = in.vec3<Scalar>(0.0, 20.0);
    u.accel = in.vec3<Scalar>(0.0, 50.0);
    u.theta_d = in.vec3<Scalar>(0.5, 2.0);
    u.zeta_external = in.vec3<Scalar>(0.0, 5.0);
    V3 tau = in.vec3<Scalar>(0.0, 1.0);
    const Snapshot<V3> tau_before(tau);
    const Snapshot<Akf<Scalar>> akf_before(loop.akf());
    const Snapshot<AkfDecoupled<Scalar>> akf_decoupled_before(loop.akf_decoupled());
    const Snapshot<Lfdm<Scalar>> lfdm_before(loop.lfdm());
    const Snapshot<Amb<Scalar>> amb_before(loop.amb());
    const Snapshot<PdController<Scalar>> pd_before(loop.pd());
    const LoopState<Scalar> before(loop);
    const double akf_scale =
        decoupled ? rounding_scale(loop.akf_decoupled()) : rounding_scale(loop.akf());
    const auto akf_unchanged = [&] {
      return decoupled ? akf_decoupled_before.unchanged(loop.akf_decoupled())
                       : akf_before.unchanged(loop.akf());
    };

    const Status s = loop.step(u, tau);
    FUZZ_CHECK(known(s));
    FUZZ_CHECK(decoupled ? akf_before.unchanged(loop.akf())  // the variant not in use
                         : akf_decoupled_before.unchanged(loop.akf_decoupled()));
    const bool reference_finite =
        u.theta_d.allFinite() && (!external || u.zeta_external.allFinite());
    FUZZ_CHECK((s == Status::kNonFiniteInput) == !reference_finite);
    if (s == Status::kNonFiniteInput) {  // refused before anything moved
      FUZZ_CHECK(tau_before.unchanged(tau) && akf_unchanged() &&
                 lfdm_before.unchanged(loop.lfdm()) && amb_before.unchanged(loop.amb()) &&
                 pd_before.unchanged(loop.pd()) && LoopState<Scalar>(loop) == before);
      continue;
    }
    if (s != Status::kOk) {  // the PD torque overflowed, after the estimators' step
      FUZZ_CHECK(s == Status::kNumericalFailure);
      FUZZ_CHECK(tau_before.unchanged(tau) && pd_before.unchanged(loop.pd()));
      FUZZ_CHECK(Snapshot<V3>(before.applied).unchanged(loop.applied_torque()));
      continue;
    }
    FUZZ_CHECK(tau.allFinite() && loop.applied_torque() == tau && *loop.failed_stage() == '\0');
    for (int j = 0; j < kJoints; ++j) {
      if (limit(j) > Scalar(0) && std::isfinite(limit(j))) {
        FUZZ_CHECK(std::abs(tau(j)) <= limit(j));
      }
    }
    FUZZ_CHECK(loop.compensation_weight() >= Scalar(0) && loop.compensation_weight() <= Scalar(1));
    FUZZ_CHECK(loop.samples() == before.samples + 1);
    for (int i = 0; i < kEstimators; ++i) {
      const Estimator e = Estimator(i);
      if (before.health[i] == Health::kFailed) {  // failed for good
        FUZZ_CHECK(loop.health(e) == Health::kFailed && loop.failure(e) == before.failure[i] &&
                   loop.failed_at(e) == before.failed_at[i]);
      }
      if (loop.health(e) == Health::kFailed) {
        FUZZ_CHECK(loop.failure(e) != Status::kOk && loop.failed_at(e) >= 0);
      }
      FUZZ_CHECK((loop.health(e) == Health::kOff) == !loop.config().runs(e));
      if (loop.health(e) != Health::kOff) FUZZ_CHECK(loop.estimate(e).allFinite());
    }
    // A failed estimator (this step refused, or failed earlier) and a held LFDM or AMB have not
    // moved; the others have finite estimates, the AKF a valid state.
    if (loop.health(Estimator::kAkf) == Health::kFailed) {
      FUZZ_CHECK(akf_unchanged());
    } else {
      FUZZ_CHECK(loop.akf_estimate().allFinite());
      FUZZ_CHECK(decoupled ? akf_state_ok(loop.akf_decoupled(), akf_scale)
                           : akf_state_ok(loop.akf(), akf_scale));
    }
    if (loop.health(Estimator::kLfdm) == Health::kFresh) {
      FUZZ_CHECK(loop.lfdm_estimate().allFinite());
    } else {
      FUZZ_CHECK(lfdm_before.unchanged(loop.lfdm()));
    }
    if (loop.health(Estimator::kAmb) == Health::kFresh) {
      FUZZ_CHECK(loop.amb_estimate().allFinite());
    } else {
      FUZZ_CHECK(amb_before.unchanged(loop.amb()));
    }
  }
}

}  // namespace deltaest::fuzz

DELTAEST_FUZZ_HARNESS(deltaest::fuzz::run)
