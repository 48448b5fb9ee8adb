// control_loop.hpp — one full sample of the controller side: the three estimators observe the
// measurements (AKF, LFDM, AMB side by side), the PD controller of eq. (37) acts on the tracking
// error, and the estimate chosen for compensation is added, scaled by λ of eq. (35).
#pragma once

#include <stdexcept>
#include <string>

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

template <typename Scalar>
struct ControlLoopConfig {
  AkfConfig<Scalar> akf;
  bool akf_decoupled = false;  ///< use the per-joint AKF approximation instead of the full filter
  LfdmConfig<Scalar> lfdm;
  PdConfig<Scalar> pd;
  AdaptiveGainConfig<Scalar> gain;
  Compensation compensation = Compensation::kNone;

  /// Empty when valid, otherwise what is wrong. The sample times must agree.
  std::string validate() const {
    for (const std::string& why : {akf.validate(), lfdm.validate(), pd.validate(), gain.validate()}) {
      if (!why.empty()) return why;
    }
    if (akf.dt != pd.dt || lfdm.dt != pd.dt) return "akf.dt, lfdm.dt and pd.dt must be equal";
    return {};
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

  /// Throws std::invalid_argument when `config` fails validation.
  ControlLoop(const DeltaRobot<Scalar>& robot, const Config& config)
      : config_(checked(config)),
        akf_(config.akf),
        akf_decoupled_(config.akf),
        lfdm_(config.lfdm),
        amb_(robot),
        pd_(config.pd) {}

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
  const Akf<Scalar>& akf() const noexcept { return akf_; }
  const AkfDecoupled<Scalar>& akf_decoupled() const noexcept { return akf_decoupled_; }

 private:
  static const Config& checked(const Config& c) {
    if (const std::string why = c.validate(); !why.empty()) throw std::invalid_argument(why);
    return c;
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
