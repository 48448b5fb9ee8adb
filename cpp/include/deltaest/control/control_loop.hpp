// control_loop.hpp — one full sample of the controller side: the three estimators observe the
// measurements (AKF, LFDM, AMB side by side), the PD controller of eq. (37) acts on the tracking
// error, and the estimate chosen for compensation is added, scaled by λ of eq. (35).
#pragma once

#include "deltaest/config_error.hpp"
#include "deltaest/control/adaptive_gain.hpp"
#include "deltaest/control/pd_controller.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"

namespace deltaest {

/// Which estimate is fed forward: none (PD alone), one of the estimators, or one the caller
/// supplies (the simulator passes the true ζ to show the ideal compensation).
enum class Compensation : int { kNone = 0, kAkf = 1, kLfdm = 2, kAmb = 3, kExternal = 4 };

/// The tuning of the whole controller. The plant facts are not here: ControlLoop takes the robot
/// (hence Ī) and the sample time T.
template <typename Scalar>
struct ControlLoopConfig {
  AkfConfig<Scalar> akf;
  bool akf_decoupled = false;  ///< use the per-joint AKF approximation instead of the full filter
  LfdmConfig<Scalar> lfdm;
  PdConfig<Scalar> pd;
  AdaptiveGainConfig<Scalar> gain;
  Compensation compensation = Compensation::kNone;

  /// ok() when valid, otherwise the first bad field, in the section "akf", "lfdm" or
  /// "controller" (the PD gains and the adaptive gain).
  ConfigError validate() const noexcept {
    return detail::first_error(detail::in_section(akf.validate(), "akf"),
                               detail::in_section(lfdm.validate(), "lfdm"),
                               detail::in_section(pd.validate(), "controller"),
                               detail::in_section(gain.validate(), "controller"));
  }
};

/// Measurements and reference of one sample.
template <typename Scalar>
struct ControlInput {
  Vec3<Scalar> theta;    ///< encoder angles θ_m [rad]
  Vec3<Scalar> dtheta;   ///< (pseudo-)measured joint velocity [rad/s]
  Vec3<Scalar> accel;    ///< platform acceleration, base frame, gravity removed [m/s²]
  Vec3<Scalar> theta_d;  ///< desired joint angles [rad]
  Vec3<Scalar> zeta_external = Vec3<Scalar>::Zero();  ///< used with Compensation::kExternal
};

template <typename Scalar>
class ControlLoop {
 public:
  using Config = ControlLoopConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// The paper's loop: the Table 2 robot, T = 1 ms, the default configuration.
  ControlLoop() noexcept {}

#if defined(__cpp_exceptions)
  /// The loop for `robot` sampled every `dt` = T [s]: Ī = robot.nominal_inertia() serves the
  /// AKF, the LFDM and the AMB alike. Throws ConfigException naming the bad field when
  /// validate() fails.
  ControlLoop(const DeltaRobot<Scalar>& robot, Scalar dt, const Config& config) {
    detail::require(validate(dt, config));
    assign(robot, dt, config);
  }
#endif

  /// ok() when `dt` (finite and positive, field "dt") and `config` can build the loop.
  static ConfigError validate(Scalar dt, const Config& config) noexcept {
    return detail::first_error(detail::check_positive_scalar("dt", dt), config.validate());
  }

  /// Rebuilds the loop, as reset(): kInvalidConfig and the loop unchanged when validate()
  /// fails.
  Status configure(const DeltaRobot<Scalar>& robot, Scalar dt, const Config& config) noexcept {
    if (const ConfigError e = validate(dt, config); !e.ok()) return e.status;
    assign(robot, dt, config);
    return Status::kOk;
  }

  /// One sample: all estimators observe (with the torque applied over the last interval, the
  /// paper's assumption 2), then τ = PD(θ_d − θ_m) + λ ζ̂. On a non-kOk status τ and the
  /// applied-torque memory are unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const ControlInput<Scalar>& in, V3& tau) noexcept {
    MeasVec<Scalar> z;
    z << in.theta, in.dtheta;
    failed_stage_ = "AKF";
    Status s = config_.akf_decoupled ? akf_decoupled_.step(z, tau_prev_) : akf_.step(z, tau_prev_);
    if (s != Status::kOk) return s;
    failed_stage_ = "LFDM";
    if ((s = lfdm_.step(in.dtheta, tau_prev_)) != Status::kOk) return s;
    failed_stage_ = "AMB";
    if ((s = amb_.step(in.theta, in.dtheta, in.accel, tau_prev_)) != Status::kOk) return s;
    failed_stage_ = "PD controller";
    const V3 e = in.theta_d - in.theta;
    V3 tau_pd;
    if ((s = pd_.step(e, tau_pd)) != Status::kOk) return s;
    failed_stage_ = "compensated torque";
    lambda_ = adaptive_gain(config_.gain, e);
    V3 zeta = V3::Zero();
    switch (config_.compensation) {
      case Compensation::kNone: break;
      case Compensation::kAkf: zeta = akf_estimate(); break;
      case Compensation::kLfdm: zeta = lfdm_.estimate(); break;
      case Compensation::kAmb: zeta = amb_.estimate(); break;
      case Compensation::kExternal: zeta = in.zeta_external; break;
    }
    const V3 out = tau_pd + lambda_.cwiseProduct(zeta);
    if (!out.allFinite()) return Status::kNumericalFailure;
    failed_stage_ = "";
    tau = out;
    tau_prev_ = out;
    return Status::kOk;
  }

  void reset() noexcept {
    akf_.reset();
    akf_decoupled_.reset();
    lfdm_.reset();
    amb_.reset();
    pd_.reset();
    tau_prev_.setZero();
    lambda_.setOnes();
  }

  V3 akf_estimate() const noexcept {
    return config_.akf_decoupled ? akf_decoupled_.estimate() : akf_.estimate();
  }
  const V3& lfdm_estimate() const noexcept { return lfdm_.estimate(); }
  const V3& amb_estimate() const noexcept { return amb_.estimate(); }
  const V3& lambda() const noexcept { return lambda_; }  ///< λ of the last sample (eq. 35)
  /// The part of the last step() that failed ("AKF", "LFDM", "AMB", ...), "" after success.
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
  const PdController<Scalar>& pd() const noexcept { return pd_; }

 private:
  /// Configures every part from validated values; Ī is derived here, once.
  void assign(const DeltaRobot<Scalar>& robot, Scalar dt, const Config& config) noexcept {
    const Scalar inertia = robot.nominal_inertia();
    config_ = config;
    // Cannot fail: validate(dt, config) passed and a DeltaRobot's Ī is positive.
    akf_.configure(config.akf, inertia, dt);
    akf_decoupled_.configure(config.akf, inertia, dt);
    lfdm_.configure(config.lfdm, inertia, dt);
    amb_.configure(robot);
    pd_.configure(config.pd, dt);
    reset();
  }

  Config config_;
  Akf<Scalar> akf_;
  AkfDecoupled<Scalar> akf_decoupled_;
  Lfdm<Scalar> lfdm_;
  Amb<Scalar> amb_;
  PdController<Scalar> pd_;
  V3 tau_prev_ = V3::Zero();
  V3 lambda_ = V3::Ones();
  const char* failed_stage_ = "";
};

}  // namespace deltaest
