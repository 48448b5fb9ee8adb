// control_loop.hpp — one full sample of the controller side: the three estimators observe the
// measurements (AKF, LFDM, AMB side by side, and on request the momentum observer, the ESO and
// the model-aided AKF of docs/estimators.md), the PD controller of eq. (37) acts on the tracking
// error, and the estimate chosen for compensation is added, scaled by λ of eq. (35).
//
// Invariant: the loop keeps running through missing or non-finite measurements and through an
// estimator's numerical failure (the fault policy of docs/realtime.md, "Faults"): every step
// that returns kOk writes a finite torque, within torque_limit where one is set.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "deltaest/config_error.hpp"
#include "deltaest/control/adaptive_gain.hpp"
#include "deltaest/control/pd_controller.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"
#include "deltaest/model/friction.hpp"

namespace deltaest {

namespace detail {

/// A per-joint torque limit [N·m] is valid when every entry is ≥ 0 (0 or +inf = none; NaN not).
template <typename Scalar>
ConfigError check_torque_limit(const Vec3<Scalar>& limit) noexcept {
  return check_entries(
      "torque_limit", limit, [](Scalar v) { return v >= Scalar(0); },
      "non-negative (0 or inf = none)");
}

/// Clips each τ_j to ±limit_j where that limit is set (finite and positive); true when some
/// entry was clipped. Real-time safe: no allocation, no exceptions, bounded time.
template <typename Scalar>
bool clip_torque(Vec3<Scalar>& tau, const Vec3<Scalar>& limit) noexcept {
  bool clipped = false;
  for (int j = 0; j < kJoints; ++j) {
    const Scalar lim = limit(j);
    if (lim > Scalar(0) && lim < std::numeric_limits<Scalar>::infinity() &&
        !(std::abs(tau(j)) <= lim)) {
      tau(j) = std::min(std::max(tau(j), -lim), lim);
      clipped = true;
    }
  }
  return clipped;
}

}  // namespace detail

/// Which estimate is fed forward: none (PD alone), one of the estimators, or one the caller
/// supplies (the simulator passes the true ζ to show the ideal compensation).
enum class Compensation : int {
  kNone = 0,
  kAkf = 1,
  kLfdm = 2,
  kAmb = 3,
  kExternal = 4,
  kMomentum = 5,  ///< the momentum observer (linear compensation of its ζ̂ as the others')
  kEso = 6,       ///< the ESO: linear ADRC's compensation of the extended state
  kAkfModel = 7,  ///< the model-aided AKF
};

/// The estimators of the loop, the indices of ControlLoop::health(): the paper's three, which
/// run on every sample, then the baselines of docs/estimators.md, which run when
/// ControlLoopConfig::observers names them or when they compensate.
enum class Estimator : int { kAkf = 0, kLfdm = 1, kAmb = 2, kMomentum = 3, kEso = 4, kAkfModel = 5 };
inline constexpr int kPaperEstimators = 3;  ///< AKF, LFDM, AMB
inline constexpr int kEstimators = 6;       ///< all of Estimator

/// The bit of estimator `e` in ControlLoopConfig::observers.
constexpr unsigned observer_bit(Estimator e) noexcept { return 1u << unsigned(e); }
/// Every bit ControlLoopConfig::observers may hold: the three baselines.
inline constexpr unsigned kObserverBits = observer_bit(Estimator::kMomentum) |
                                          observer_bit(Estimator::kEso) |
                                          observer_bit(Estimator::kAkfModel);

/// The estimator whose estimate `c` feeds forward, −1 for none and external.
constexpr int compensating_estimator(Compensation c) noexcept {
  switch (c) {
    case Compensation::kAkf: return int(Estimator::kAkf);
    case Compensation::kLfdm: return int(Estimator::kLfdm);
    case Compensation::kAmb: return int(Estimator::kAmb);
    case Compensation::kMomentum: return int(Estimator::kMomentum);
    case Compensation::kEso: return int(Estimator::kEso);
    case Compensation::kAkfModel: return int(Estimator::kAkfModel);
    case Compensation::kNone:
    case Compensation::kExternal: return -1;
  }
  return -1;
}

/// How an estimator's estimate of one sample came about (docs/realtime.md, "Faults").
enum class Health : std::int8_t {
  kFresh = 0,   ///< it took this sample's measurements
  kHeld = 1,    ///< a measurement it needs was missing: the AKF predicted only, the others held
  kFailed = 2,  ///< it failed numerically at this or an earlier sample; its estimate is frozen
  kOff = 3,     ///< a baseline the loop does not run (ControlLoopConfig::observers)
};

/// "fresh", "held" or "failed" (static storage, never null).
constexpr const char* to_string(Health h) noexcept {
  switch (h) {
    case Health::kFresh: return "fresh";
    case Health::kHeld: return "held";
    case Health::kFailed: return "failed";
    case Health::kOff: return "off";
  }
  return "unknown";
}

/// "AKF", "LFDM", "AMB", "momentum observer", "ESO" or "model-aided AKF" (static storage,
/// never null).
constexpr const char* to_string(Estimator e) noexcept {
  switch (e) {
    case Estimator::kAkf: return "AKF";
    case Estimator::kLfdm: return "LFDM";
    case Estimator::kAmb: return "AMB";
    case Estimator::kMomentum: return "momentum observer";
    case Estimator::kEso: return "ESO";
    case Estimator::kAkfModel: return "model-aided AKF";
  }
  return "unknown";
}

/// The tuning of the whole controller. The plant facts are not here: ControlLoop takes the robot
/// (hence Ī) and the sample time T.
template <typename Scalar>
struct ControlLoopConfig {
  AkfConfig<Scalar> akf;
  bool akf_decoupled = false;  ///< use the per-joint AKF approximation instead of the full filter
  LfdmConfig<Scalar> lfdm;
  MomentumObserverConfig<Scalar> momentum;  ///< gains of the momentum observer
  EsoConfig<Scalar> eso;                    ///< bandwidths of the ESO
  /// The baselines run beside the paper's three: a sum of observer_bit(e) for e among kMomentum,
  /// kEso and kAkfModel (0 = none, the default: the loop costs what the paper's does). The
  /// compensating estimator runs whatever this holds. The model-aided AKF takes `akf` (the
  /// full filter) and the loop's robot and friction model.
  unsigned observers = 0;
  PdConfig<Scalar> pd;
  AdaptiveGainConfig<Scalar> gain;
  Compensation compensation = Compensation::kNone;
  /// The compensation λζ̂ fades out linearly over this many consecutive samples on which the
  /// compensating estimator is not fresh (weight w = level/fade_samples, the level one lower per
  /// such sample, one higher per fresh sample, within [0, fade_samples]), and back in at the same
  /// rate when data returns. ≥ 1; 50 samples = 50 ms at T = 1 ms.
  int fade_samples = 50;
  /// The controller's own torque limit per joint [N·m]: τ_j is clipped to ±torque_limit_j before
  /// it is output and before the estimators see it as the applied torque. 0 or +inf = none.
  Vec3<Scalar> torque_limit = Vec3<Scalar>::Zero();

  /// Whether estimator `e` runs: the paper's three always, a baseline when `observers` names it
  /// or it compensates.
  bool runs(Estimator e) const noexcept {
    return int(e) < kPaperEstimators || (observers & observer_bit(e)) != 0 ||
           compensating_estimator(compensation) == int(e);
  }

  /// ok() when valid, otherwise the first bad field, in the section "akf", "lfdm", "momentum",
  /// "eso" or "controller" (the PD gains, the adaptive gain, observers, fade_samples and
  /// torque_limit; the model-aided AKF needs akf_decoupled false).
  ConfigError validate() const noexcept {
    return detail::first_error(
        detail::in_section(akf.validate(), "akf"), detail::in_section(lfdm.validate(), "lfdm"),
        detail::in_section(momentum.validate(), "momentum"),
        detail::in_section(eso.validate(), "eso"),
        detail::in_section((observers & ~kObserverBits) == 0
                               ? ConfigError{}
                               : detail::invalid("observers", double(observers),
                                                 "a sum of the bits of momentum (8), eso (16) "
                                                 "and akf_model (32)"),
                           "controller"),
        detail::in_section(!(akf_decoupled && runs(Estimator::kAkfModel))
                               ? ConfigError{}
                               : detail::invalid("decoupled", 1.0,
                                                 "false when the model-aided AKF runs (it "
                                                 "extends the full filter)"),
                           "akf"),
        detail::in_section(pd.validate(), "controller"),
        detail::in_section(gain.validate(), "controller"),
        detail::in_section(fade_samples >= 1 ? ConfigError{}
                                             : detail::invalid("fade_samples", fade_samples,
                                                               "an integer of at least 1"),
                           "controller"),
        detail::in_section(detail::check_torque_limit(torque_limit), "controller"));
  }
};

/// Measurements and reference of one sample. A measured channel that is not finite counts as
/// missing; `valid = false` marks the whole sample missing (e.g. a bus timeout), whatever the
/// channels hold.
template <typename Scalar>
struct ControlInput {
  Vec3<Scalar> theta;    ///< encoder angles θ_m [rad]
  Vec3<Scalar> dtheta;   ///< (pseudo-)measured joint velocity [rad/s]
  Vec3<Scalar> accel;    ///< platform acceleration, base frame, gravity removed [m/s²]
  Vec3<Scalar> theta_d;  ///< desired joint angles [rad]
  Vec3<Scalar> zeta_external = Vec3<Scalar>::Zero();  ///< used with Compensation::kExternal
  bool valid = true;     ///< false: the measurements of this sample are missing
};

template <typename Scalar>
class ControlLoop {
 public:
  using Config = ControlLoopConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// The paper's loop: the Table 2 robot, T = 1 ms, the default configuration.
  ControlLoop() noexcept { reset(); }

#if defined(__cpp_exceptions)
  /// The loop for `robot` sampled every `dt` = T [s]: Ī = robot.nominal_inertia() serves every
  /// estimator alike; `friction` (copied, may be null) is the model-aided AKF's friction model.
  /// Throws ConfigException naming the bad field when validate() fails.
  ControlLoop(const DeltaRobot<Scalar>& robot, Scalar dt, const Config& config,
              const Friction<Scalar>* friction = nullptr) {
    detail::require(validate(dt, config));
    assign(robot, dt, config, friction);
  }
#endif

  /// ok() when `dt` (finite and positive, field "dt") and `config` can build the loop.
  static ConfigError validate(Scalar dt, const Config& config) noexcept {
    return detail::first_error(detail::check_positive_scalar("dt", dt), config.validate());
  }

  /// Rebuilds the loop, as reset(): kInvalidConfig and the loop unchanged when validate()
  /// fails. `friction` (copied, may be null) as in the constructor.
  Status configure(const DeltaRobot<Scalar>& robot, Scalar dt, const Config& config,
                   const Friction<Scalar>* friction = nullptr) noexcept {
    if (const ConfigError e = validate(dt, config); !e.ok()) return e.status;
    assign(robot, dt, config, friction);
    return Status::kOk;
  }

  /// One sample (the fault policy of docs/realtime.md, "Faults"): every estimator that is not
  /// failed observes the sample with the torque applied over the last interval (the paper's
  /// assumption 2) if the measurements it needs are there and finite (AKF: θ, θ̇; LFDM: θ̇;
  /// AMB: θ, θ̇, a; momentum observer and model-aided AKF: θ, θ̇; ESO: θ); otherwise the AKF,
  /// the model-aided AKF and the ESO predict only (the AKFs' adaptive windows ingest nothing),
  /// the LFDM, the AMB and the momentum observer hold their estimate (the momentum observer
  /// starts its difference p_k − p_{k−1} again at the next sample it takes). The baselines
  /// step only when they run (Config::runs; health kOff otherwise). An estimator whose step
  /// fails is marked failed
  /// from this sample on (health(), failure(), failed_at()) and never steps again. Then
  /// τ = PD(θ_d − θ) + w λ ζ̂, with θ_j the measured angle, or where that is missing the AKF's
  /// predicted θ̂_j (the last good θ_j once the AKF has failed); w the fade weight (fade_samples);
  /// ζ̂ the compensating estimate; each τ_j clipped to ±torque_limit_j where one is set.
  /// Returns kOk with a finite τ; or kNonFiniteInput, with τ, the applied torque and the whole
  /// loop unchanged, for a non-finite θ_d (failed_stage() "PD controller") or ζ_external under
  /// kExternal ("compensated torque"); or kNumericalFailure ("PD controller", τ and the applied
  /// torque unchanged, the estimators having taken their step) when the PD torque overflows (a
  /// finite but absurd error, |e| ≳ 1e306 rad).
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const ControlInput<Scalar>& in, V3& tau) noexcept {
    if (!in.theta_d.allFinite()) {  // the PD's set point
      failed_stage_ = "PD controller";
      return Status::kNonFiniteInput;
    }
    if (config_.compensation == Compensation::kExternal && !in.zeta_external.allFinite()) {
      failed_stage_ = "compensated torque";
      return Status::kNonFiniteInput;
    }
    const bool theta_ok = in.valid && in.theta.allFinite();
    const bool dtheta_ok = in.valid && in.dtheta.allFinite();
    const bool accel_ok = in.valid && in.accel.allFinite();

    // AKF: update, or prediction only when θ or θ̇ is missing.
    if (health_[0] != Health::kFailed) {
      Status s;
      if (theta_ok && dtheta_ok) {
        MeasVec<Scalar> z;
        z << in.theta, in.dtheta;
        s = config_.akf_decoupled ? akf_decoupled_.step(z, tau_prev_) : akf_.step(z, tau_prev_);
      } else {
        s = config_.akf_decoupled ? akf_decoupled_.predict(tau_prev_) : akf_.predict(tau_prev_);
      }
      observe(0, s, theta_ok && dtheta_ok);
    }
    if (health_[1] != Health::kFailed) {
      observe(1, dtheta_ok ? lfdm_.step(in.dtheta, tau_prev_) : Status::kOk, dtheta_ok);
    }
    if (health_[2] != Health::kFailed) {
      const bool ok = theta_ok && dtheta_ok && accel_ok;
      observe(2, ok ? amb_.step(in.theta, in.dtheta, in.accel, tau_prev_) : Status::kOk, ok);
    }
    const bool z_ok = theta_ok && dtheta_ok;
    if (health_[3] != Health::kFailed && health_[3] != Health::kOff) {
      if (!z_ok) momentum_.skip();
      observe(3, z_ok ? momentum_.step(in.theta, in.dtheta, tau_prev_) : Status::kOk, z_ok);
    }
    if (health_[4] != Health::kFailed && health_[4] != Health::kOff) {
      observe(4, theta_ok ? eso_.step(in.theta, tau_prev_) : eso_.predict(tau_prev_), theta_ok);
    }
    if (health_[5] != Health::kFailed && health_[5] != Health::kOff) {
      Status s;
      if (z_ok) {
        MeasVec<Scalar> z;
        z << in.theta, in.dtheta;
        s = akf_model_.step(z, tau_prev_);
      } else {
        s = akf_model_.predict(tau_prev_);
      }
      observe(5, s, z_ok);
    }

    // The angles the PD acts on: measured where finite, else predicted (or last good).
    V3 theta = in.theta;
    if (!theta_ok) {
      const V3 predicted = config_.akf_decoupled ? V3(akf_decoupled_.x().template head<kJoints>())
                                                 : V3(akf_.x().template head<kJoints>());
      const bool use_akf = health_[0] != Health::kFailed;
      for (int j = 0; j < kJoints; ++j) {
        if (!in.valid || !std::isfinite(in.theta(j))) {
          theta(j) = use_akf ? predicted(j) : theta_good_(j);
        }
      }
    }
    const V3 e = in.theta_d - theta;
    V3 tau_pd;
    if (const Status s = pd_.step(e, tau_pd); s != Status::kOk) {
      failed_stage_ = "PD controller";
      return s;
    }
    theta_good_ = theta;
    lambda_ = adaptive_gain(config_.gain, e);
    const int source = compensating_estimator(config_.compensation);
    V3 zeta = V3::Zero();
    if (source >= 0) {
      zeta = estimate(Estimator(source));
    } else if (config_.compensation == Compensation::kExternal) {
      zeta = in.zeta_external;
    }
    if (source >= 0) {
      const bool fresh = health_[source] == Health::kFresh;
      fade_level_ = fresh ? std::min(fade_level_ + 1, config_.fade_samples)
                          : std::max(fade_level_ - 1, 0);
      if (fade_level_ < config_.fade_samples) {
        zeta *= Scalar(fade_level_) / Scalar(config_.fade_samples);
      }
    }
    V3 out = tau_pd + lambda_.cwiseProduct(zeta);
    detail::clip_torque(out, config_.torque_limit);
    if (!out.allFinite()) out = tau_pd;  // cannot happen: every estimate kept is finite
    failed_stage_ = "";
    ++samples_;
    tau = out;
    tau_prev_ = out;
    return Status::kOk;
  }

  void reset() noexcept {
    akf_.reset();
    akf_decoupled_.reset();
    lfdm_.reset();
    amb_.reset();
    momentum_.reset();
    eso_.reset();
    akf_model_.reset();
    pd_.reset();
    tau_prev_.setZero();
    lambda_.setOnes();
    theta_good_ = config_.akf.x0.template head<kJoints>();
    fade_level_ = config_.fade_samples;
    samples_ = 0;
    for (int i = 0; i < kEstimators; ++i) {
      health_[i] = config_.runs(Estimator(i)) ? Health::kFresh : Health::kOff;
      failure_[i] = Status::kOk;
      failed_at_[i] = -1;
    }
  }

  V3 akf_estimate() const noexcept {
    return config_.akf_decoupled ? akf_decoupled_.estimate() : akf_.estimate();
  }
  const V3& lfdm_estimate() const noexcept { return lfdm_.estimate(); }
  const V3& amb_estimate() const noexcept { return amb_.estimate(); }
  /// The estimate of estimator `e` (zero for a baseline that does not run).
  V3 estimate(Estimator e) const noexcept {
    switch (e) {
      case Estimator::kAkf: return akf_estimate();
      case Estimator::kLfdm: return lfdm_.estimate();
      case Estimator::kAmb: return amb_.estimate();
      case Estimator::kMomentum: return momentum_.estimate();
      case Estimator::kEso: return eso_.estimate();
      case Estimator::kAkfModel: return akf_model_.estimate();
    }
    return V3::Zero();
  }
  const V3& lambda() const noexcept { return lambda_; }  ///< λ of the last sample (eq. 35)
  /// How each estimator's estimate of the last sample came about.
  Health health(Estimator e) const noexcept { return health_[int(e)]; }
  /// The status of the step that made `e` fail, kOk while it has not failed.
  Status failure(Estimator e) const noexcept { return failure_[int(e)]; }
  /// The sample (0 = the first step() after reset()) at which `e` failed, −1 while it has not.
  std::int64_t failed_at(Estimator e) const noexcept { return failed_at_[int(e)]; }
  /// The fade weight w ∈ [0, 1] of the compensation in the last sample (fade_samples).
  Scalar compensation_weight() const noexcept {
    return Scalar(fade_level_) / Scalar(config_.fade_samples);
  }
  /// Samples stepped since reset().
  std::int64_t samples() const noexcept { return samples_; }
  /// The part of the last step() that failed ("PD controller", "compensated torque"), "" after
  /// success.
  const char* failed_stage() const noexcept { return failed_stage_; }
  const V3& applied_torque() const noexcept { return tau_prev_; }
  const Config& config() const noexcept { return config_; }
  Scalar dt() const noexcept { return pd_.dt(); }                  ///< T [s]
  Scalar inertia() const noexcept { return akf_.inertia(); }       ///< Ī of the robot [kg·m²]
  const DeltaRobot<Scalar>& robot() const noexcept { return amb_.robot(); }
  const Akf<Scalar>& akf() const noexcept { return akf_; }
  const AkfDecoupled<Scalar>& akf_decoupled() const noexcept { return akf_decoupled_; }
  const Lfdm<Scalar>& lfdm() const noexcept { return lfdm_; }
  const Amb<Scalar>& amb() const noexcept { return amb_; }
  const MomentumObserver<Scalar>& momentum() const noexcept { return momentum_; }
  const Eso<Scalar>& eso() const noexcept { return eso_; }
  const ModelAidedAkf<Scalar>& akf_model() const noexcept { return akf_model_; }
  const PdController<Scalar>& pd() const noexcept { return pd_; }

 private:
  /// Configures every part from validated values; Ī is derived here, once.
  void assign(const DeltaRobot<Scalar>& robot, Scalar dt, const Config& config,
              const Friction<Scalar>* friction) noexcept {
    const Scalar inertia = robot.nominal_inertia();
    config_ = config;
    // Cannot fail: validate(dt, config) passed and a DeltaRobot's Ī is positive.
    akf_.configure(config.akf, inertia, dt);
    akf_decoupled_.configure(config.akf, inertia, dt);
    lfdm_.configure(config.lfdm, inertia, dt);
    amb_.configure(robot);
    momentum_.configure(config.momentum, robot, dt);
    eso_.configure(config.eso, inertia, dt);
    akf_model_.configure(config.akf, robot, dt, friction);
    pd_.configure(config.pd, dt);
    reset();
  }

  /// Records estimator i's health for this sample from its status `s` and whether it had its
  /// measurements (`fresh`).
  void observe(int i, Status s, bool fresh) noexcept {
    if (s != Status::kOk) {
      health_[i] = Health::kFailed;
      failure_[i] = s;
      failed_at_[i] = samples_;
    } else {
      health_[i] = fresh ? Health::kFresh : Health::kHeld;
    }
  }

  Config config_;
  Akf<Scalar> akf_;
  AkfDecoupled<Scalar> akf_decoupled_;
  Lfdm<Scalar> lfdm_;
  Amb<Scalar> amb_;
  MomentumObserver<Scalar> momentum_;
  Eso<Scalar> eso_;
  ModelAidedAkf<Scalar> akf_model_;
  PdController<Scalar> pd_;
  V3 tau_prev_ = V3::Zero();
  V3 lambda_ = V3::Ones();
  V3 theta_good_ = V3::Zero();  ///< the angles the PD acted on last
  int fade_level_ = 0;          ///< fade weight × fade_samples
  std::int64_t samples_ = 0;
  Health health_[kEstimators] = {Health::kFresh, Health::kFresh, Health::kFresh,
                                 Health::kOff,   Health::kOff,   Health::kOff};
  Status failure_[kEstimators] = {Status::kOk, Status::kOk, Status::kOk,
                                  Status::kOk, Status::kOk, Status::kOk};
  std::int64_t failed_at_[kEstimators] = {-1, -1, -1, -1, -1, -1};
  const char* failed_stage_ = "";
};

// Instantiated once, in cpp/src/control.cpp.
extern template class ControlLoop<double>;
extern template class ControlLoop<float>;

}  // namespace deltaest
