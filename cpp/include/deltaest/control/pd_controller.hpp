// pd_controller.hpp — PD controller with a filtered derivative, PD(s) = k_p + k_d·N·s/(s + N)
// (paper eq. 37), discretised step-invariant (zero-order-hold equivalent) at the sample time T.
#pragma once

#include <cmath>

#include "deltaest/config_error.hpp"
#include "deltaest/model/params.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// Gains of the PD controller. Defaults: Section 6.1. The sample time is a fact of the loop:
/// the controller takes it separately.
template <typename Scalar>
struct PdConfig {
  Vec3<Scalar> kp = Vec3<Scalar>::Constant(Scalar(25));  ///< proportional gain [N·m/rad]
  Vec3<Scalar> kd = Vec3<Scalar>::Constant(Scalar(1));   ///< derivative gain [N·m·s/rad]
  Scalar n = Scalar(100);                                ///< derivative filter pole N [rad/s]

  /// ok() when valid, otherwise the first bad field.
  ConfigError validate() const noexcept {
    return detail::first_error(detail::check_positive_scalar("n", n),
                               detail::check_non_negative("kp", kp),
                               detail::check_non_negative("kd", kd));
  }
};

/// τ_PD,k = k_p e_k + d_k with d_k = a d_{k−1} + k_d N (e_k − e_{k−1}), a = e^(−N T): the exact
/// sampled response of k_d N s/(s + N) to a piecewise-constant error. The first sample has no
/// derivative kick (e_{−1} = e_0, d_{−1} = 0).
template <typename Scalar>
class PdController {
 public:
  using Config = PdConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// The paper's controller (Section 6.1) at T = 1 ms.
  PdController() noexcept { assign(Config(), Scalar(kPaperSampleTime)); }

#if defined(__cpp_exceptions)
  /// `config` sampled every `dt` = T [s]. Throws ConfigException naming the bad field when
  /// validate() fails.
  PdController(const Config& config, Scalar dt) {
    detail::require(validate(config, dt));
    assign(config, dt);
  }
#endif

  /// ok() when `config` and `dt` (finite and positive) can build the controller.
  static ConfigError validate(const Config& config, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_positive_scalar("dt", dt));
  }

  /// Rebuilds the controller, as reset(): kInvalidConfig and the controller unchanged when
  /// validate() fails.
  Status configure(const Config& config, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, dt); !e.ok()) return e.status;
    assign(config, dt);
    return Status::kOk;
  }

  /// One sample: tracking error e = θ_d − θ [rad] → torque [N·m]. Returns kNonFiniteInput for
  /// a NaN/inf error and kNumericalFailure when the torque overflows (a finite but huge e); τ
  /// and the state are then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& e, V3& tau) noexcept {
    if (!e.allFinite()) return Status::kNonFiniteInput;
    const V3 e_prev = started_ ? e_prev_ : e;
    const V3 d = pole_ * d_ + config_.n * config_.kd.cwiseProduct(e - e_prev);
    const V3 out = config_.kp.cwiseProduct(e) + d;
    if (!out.allFinite()) return Status::kNumericalFailure;  // then d is not finite either
    d_ = d;
    e_prev_ = e;
    started_ = true;
    tau = out;
    return Status::kOk;
  }

  void reset() noexcept {
    d_.setZero();
    e_prev_.setZero();
    started_ = false;
  }

  const Config& config() const noexcept { return config_; }
  Scalar dt() const noexcept { return dt_; }  ///< T [s]

  /// Everything step() changes: the derivative term, the previous error, whether a sample was seen.
  struct State {
    V3 d, e_prev;
    bool started;
  };
  State state() const noexcept { return {d_, e_prev_, started_}; }
  /// Continues from `s` (from state() of a controller with the same gains and T);
  /// kNonFiniteInput, state unchanged, unless `s` is finite.
  Status restore(const State& s) noexcept {
    if (!(s.d.allFinite() && s.e_prev.allFinite())) return Status::kNonFiniteInput;
    d_ = s.d;
    e_prev_ = s.e_prev;
    started_ = s.started;
    return Status::kOk;
  }

 private:
  void assign(const Config& config, Scalar dt) noexcept {
    config_ = config;
    dt_ = dt;
    pole_ = std::exp(-config.n * dt);
    reset();
  }

  Config config_;
  Scalar dt_ = 0;
  Scalar pole_ = 0;
  V3 d_ = V3::Zero();
  V3 e_prev_ = V3::Zero();
  bool started_ = false;
};

// Instantiated once, in cpp/src/control.cpp.
extern template class PdController<double>;
extern template class PdController<float>;

}  // namespace deltaest
