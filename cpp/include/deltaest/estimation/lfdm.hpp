// lfdm.hpp — the low-pass filtered dynamic model (LFDM) estimator of paper eqs. (24)–(31),
// discretised exactly: zero-order hold for the torque, first-order hold for the velocity.
//
// Invariant: the configuration passed validation; the filter coefficients are fixed by the
// constructor or configure(). A step that returns anything but Status::kOk leaves the state as it was.
#pragma once

#include <cmath>

#include "deltaest/config_error.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// Tuning of the LFDM of `N` joints (3 by default). Default: σ = 5 rad/s for every joint
/// (Section 6.1). The plant facts (T,
/// Ī) are not tuning: the estimator takes them separately.
template <typename Scalar, int N = kJoints>
struct LfdmConfig {
  JointVec<Scalar, N> sigma = JointVec<Scalar, N>::Constant(Scalar(5));  ///< filter constants σ_i, eq. 25 [1/s]

  /// ok() when the configuration is usable, otherwise the first bad entry of sigma.
  ConfigError validate() const noexcept { return detail::check_positive("sigma", sigma); }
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
///
/// Any number of joints: nothing here is specific to a Delta, so the joint count N is the last
/// template parameter, 3 by default (`Lfdm<S>` is the Delta's), with one Ī_j per joint (or one
/// Ī for all, as for the Delta); the library compiles N = 1, 3, 6 (src/estimation.cpp).
template <typename Scalar, int N = kJoints>
class Lfdm {
 public:
  static constexpr int kJointCount = N;
  using Config = LfdmConfig<Scalar, N>;
  using JVec = JointVec<Scalar, N>;  ///< a per-joint vector (N)
  using V3 = JVec;                   ///< the name of the three-joint estimator's vector

  /// The paper's estimator: σ = 5 rad/s, Ī of the Table 2 robot, T = 1 ms.
  Lfdm() noexcept {
    assign(Config(), JVec::Constant(DeltaRobot<Scalar>().nominal_inertia()),
           Scalar(kPaperSampleTime));
  }

#if defined(__cpp_exceptions)
  /// `config` for a robot of nominal inertia `inertia` = Ī [kg·m²] sampled every `dt` = T [s].
  /// Throws ConfigException naming the bad field when validate() fails.
  Lfdm(const Config& config, Scalar inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    assign(config, JVec::Constant(inertia), dt);
  }
  /// As above with one nominal inertia per joint, `inertia`(j) = Ī_j [kg·m²].
  Lfdm(const Config& config, const JVec& inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    assign(config, inertia, dt);
  }
#endif

  /// ok() when `config`, `inertia` and `dt` can build the estimator, otherwise the first bad
  /// field ("inertia" and "dt" for the plant facts).
  static ConfigError validate(const Config& config, Scalar inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_plant_facts(inertia, dt));
  }
  /// As above with per-joint inertias (a bad one is reported as "inertia"[j]).
  static ConfigError validate(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_positive("inertia", inertia),
                               detail::check_positive_scalar("dt", dt));
  }

  /// Rebuilds the estimator, at rest: kInvalidConfig and the estimator unchanged when
  /// validate() fails.
  Status configure(const Config& config, Scalar inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    assign(config, JVec::Constant(inertia), dt);
    return Status::kOk;
  }
  /// As above with per-joint inertias.
  Status configure(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    assign(config, inertia, dt);
    return Status::kOk;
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
  /// Ī [kg·m²] of the first joint: the Ī of an estimator built from one inertia (the Delta's).
  Scalar inertia() const noexcept { return inertia_(0); }
  const JVec& inertias() const noexcept { return inertia_; }  ///< Ī_j of every joint [kg·m²]
  Scalar dt() const noexcept { return dt_; }            ///< T [s]

  /// Everything step() changes: the two filter states, the previous velocity and ζ_f.
  struct State {
    V3 y_tau, y_v, v_prev, estimate;
  };
  State state() const noexcept { return {y_tau_, y_v_, v_prev_, estimate_}; }
  /// Continues from `s` (from state() of an LFDM with the same σ, Ī and T); kNonFiniteInput,
  /// state unchanged, unless every entry of `s` is finite.
  Status restore(const State& s) noexcept {
    if (!(s.y_tau.allFinite() && s.y_v.allFinite() && s.v_prev.allFinite() &&
          s.estimate.allFinite())) {
      return Status::kNonFiniteInput;
    }
    y_tau_ = s.y_tau;
    y_v_ = s.y_v;
    v_prev_ = s.v_prev;
    estimate_ = s.estimate;
    return Status::kOk;
  }

 private:
  /// Stores a validated configuration and derives the filter coefficients.
  void assign(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    config_ = config;
    inertia_ = inertia;
    dt_ = dt;
    for (int i = 0; i < N; ++i) {
      // Coefficients in double: 1 − (1 − e^(−h))/h loses digits to cancellation for small h,
      // so it is summed as its series h/2 − h²/6 + h³/24 − … when h < 1.
      const double h = static_cast<double>(config.sigma(i)) * static_cast<double>(dt);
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
      sigma_inertia_(i) = config.sigma(i) * inertia(i);
    }
    reset();
  }

  Config config_;
  JVec inertia_ = JVec::Zero();
  Scalar dt_ = 0;
  V3 a_, one_minus_a_, foh_, sigma_inertia_;
  V3 y_tau_, y_v_, v_prev_, estimate_;
};

template <typename Scalar, int N>
Status Lfdm<Scalar, N>::step(const V3& dtheta, const V3& tau) noexcept {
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

extern template struct LfdmConfig<double, 1>;
extern template struct LfdmConfig<double, 3>;
extern template struct LfdmConfig<double, 6>;
extern template struct LfdmConfig<float, 1>;
extern template struct LfdmConfig<float, 3>;
extern template struct LfdmConfig<float, 6>;
extern template class Lfdm<double, 1>;
extern template class Lfdm<double, 3>;
extern template class Lfdm<double, 6>;
extern template class Lfdm<float, 1>;
extern template class Lfdm<float, 3>;
extern template class Lfdm<float, 6>;

}  // namespace deltaest
