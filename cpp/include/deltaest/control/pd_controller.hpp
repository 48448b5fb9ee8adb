// pd_controller.hpp — PD controller with a filtered derivative, PD(s) = k_p + k_d·N·s/(s + N)
// (paper eq. 37), discretised step-invariant (zero-order-hold equivalent) at the sample time T.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

template <typename Scalar>
struct PdConfig {
  Vec3<Scalar> kp = Vec3<Scalar>::Constant(Scalar(25));  ///< proportional gain [N·m/rad]
  Vec3<Scalar> kd = Vec3<Scalar>::Constant(Scalar(1));   ///< derivative gain [N·m·s/rad]
  Scalar n = Scalar(100);                                ///< derivative filter pole N [rad/s]
  Scalar dt = Scalar(1e-3);                              ///< sample time T [s]

  /// Empty when valid, otherwise what is wrong.
  std::string validate() const {
    if (!(std::isfinite(n) && n > 0)) return "PdConfig.n must be finite and positive";
    if (!(std::isfinite(dt) && dt > 0)) return "PdConfig.dt must be finite and positive";
    if (!(kp.allFinite() && (kp.array() >= 0).all())) return "PdConfig.kp must be finite and >= 0";
    if (!(kd.allFinite() && (kd.array() >= 0).all())) return "PdConfig.kd must be finite and >= 0";
    return {};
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

  /// Throws std::invalid_argument when `config` fails validation.
  explicit PdController(const Config& config = Config())
      : config_(config), pole_(std::exp(-config.n * config.dt)) {
    if (const std::string why = config.validate(); !why.empty()) throw std::invalid_argument(why);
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

 private:
  Config config_;
  Scalar pole_;
  V3 d_ = V3::Zero();
  V3 e_prev_ = V3::Zero();
  bool started_ = false;
};

}  // namespace deltaest
