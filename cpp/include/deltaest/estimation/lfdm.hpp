// lfdm.hpp — the low-pass filtered dynamic model (LFDM) estimator of paper eqs. (24)–(31),
// discretised exactly: zero-order hold for the torque, first-order hold for the velocity.
//
// Invariant: the configuration passed validation; the filter coefficients are fixed at
// construction. A step that returns anything but Status::kOk leaves the state as it was.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/format.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// Parameters of the LFDM. Defaults: σ = 5 rad/s for every joint (Section 6.1), T = 1 ms, Ī of
/// Table 2.
template <typename Scalar>
struct LfdmConfig {
  Vec3<Scalar> sigma = Vec3<Scalar>::Constant(Scalar(5));  ///< filter constants σ_i, eq. 25 [1/s]
  Scalar dt = Scalar(1e-3);                                  ///< sampling time T [s]
  Scalar inertia = DeltaRobot<Scalar>().nominal_inertia();   ///< nominal inertia Ī [kg·m²]

  /// Empty when the configuration is usable, otherwise a message naming the bad field.
  std::string validate() const {
    const auto bad = [](const std::string& name, Scalar v) {
      return "LfdmConfig." + name + " must be finite and positive, got " +
             format_number(double(v));
    };
    for (int i = 0; i < kJoints; ++i) {
      if (!std::isfinite(sigma(i)) || !(sigma(i) > Scalar(0))) {
        return bad("sigma[" + std::to_string(i) + "]", sigma(i));
      }
    }
    if (!std::isfinite(dt) || !(dt > Scalar(0))) return bad("dt", dt);
    if (!std::isfinite(inertia) || !(inertia > Scalar(0))) return bad("inertia", inertia);
    return {};
  }
};

/// The filtered-model estimate ζ_f = Z[ζ] of eq. (31), per joint:
///
///     ζ_f = Z[τ] − σĪ θ̇ + σĪ Z[θ̇],   Z(s) = σ/(s + σ)   (eq. 25),
///
/// which needs no acceleration. With a = e^(−σT) and h = σT, one step is
///
///     y_τ ← a y_τ + (1 − a) τ                                    (exact for τ held over T),
///     y_v ← a y_v + (1 − a) v_prev + (v − v_prev)(1 − (1 − a)/h) (exact for v linear over T),
///     ζ_f = y_τ − σĪ v + σĪ y_v,
///
/// with y_τ = y_v = v_prev = 0 initially (the robot at rest). The result is exactly Z[ζ] when the
/// plant is Ī θ̈ + ζ = τ with τ and ζ held over each sample.
template <typename Scalar>
class Lfdm {
 public:
  using Config = LfdmConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// Throws std::invalid_argument naming the bad field when `config` fails validation.
  explicit Lfdm(const Config& config = Config()) : config_(config) {
    if (const std::string why = config.validate(); !why.empty()) throw std::invalid_argument(why);
    for (int i = 0; i < kJoints; ++i) {
      // Coefficients in double: 1 − (1 − e^(−h))/h loses digits to cancellation for small h,
      // so it is summed as its series h/2 − h²/6 + h³/24 − … when h < 1.
      const double h = static_cast<double>(config.sigma(i)) * static_cast<double>(config.dt);
      const double one_minus_a = -std::expm1(-h);
      double foh = 0.0;
      if (h < 1.0) {
        double term = 1.0;  // h^k/(k+1)! with alternating sign
        for (int k = 1; k <= 30; ++k) {
          term *= -h / static_cast<double>(k + 1);
          foh -= term;
        }
      } else {
        foh = 1.0 - one_minus_a / h;
      }
      a_(i) = static_cast<Scalar>(std::exp(-h));
      one_minus_a_(i) = static_cast<Scalar>(one_minus_a);
      foh_(i) = static_cast<Scalar>(foh);
      sigma_inertia_(i) = config.sigma(i) * config.inertia;
    }
    reset();
  }

  /// One sample: `dtheta` = θ̇ at t_k [rad/s], `tau` = τ held over [t_{k−1}, t_k] [N·m].
  /// Returns kNonFiniteInput (state unchanged) for NaN/inf inputs.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& dtheta, const V3& tau) noexcept;

  /// ζ_f after the last step [N·m].
  const V3& estimate() const noexcept { return estimate_; }
  /// Back to rest: all filter states and the previous velocity zero.
  void reset() noexcept {
    y_tau_.setZero();
    y_v_.setZero();
    v_prev_.setZero();
    estimate_.setZero();
  }
  const Config& config() const noexcept { return config_; }

 private:
  Config config_;
  V3 a_, one_minus_a_, foh_, sigma_inertia_;
  V3 y_tau_, y_v_, v_prev_, estimate_;
};

template <typename Scalar>
Status Lfdm<Scalar>::step(const V3& dtheta, const V3& tau) noexcept {
  if (!dtheta.allFinite() || !tau.allFinite()) return Status::kNonFiniteInput;
  const V3 y_tau = (a_.array() * y_tau_.array() + one_minus_a_.array() * tau.array()).matrix();
  const V3 y_v = (a_.array() * y_v_.array() + one_minus_a_.array() * v_prev_.array() +
                  foh_.array() * (dtheta - v_prev_).array())
                     .matrix();
  const V3 zeta = (y_tau.array() - sigma_inertia_.array() * dtheta.array() +
                   sigma_inertia_.array() * y_v.array())
                      .matrix();
  if (!zeta.allFinite() || !y_tau.allFinite() || !y_v.allFinite()) {
    return Status::kNumericalFailure;
  }
  y_tau_ = y_tau;
  y_v_ = y_v;
  v_prev_ = dtheta;
  estimate_ = zeta;
  return Status::kOk;
}

extern template struct LfdmConfig<double>;
extern template struct LfdmConfig<float>;
extern template class Lfdm<double>;
extern template class Lfdm<float>;

}  // namespace deltaest
