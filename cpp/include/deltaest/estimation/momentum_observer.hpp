// momentum_observer.hpp — the generalised momentum observer (De Luca et al.; Haddadin, De Luca,
// Albu-Schäffer 2017) on the Delta robot's rigid-body model M(θ), C(θ, θ̇), G(θ) of eq. (1), with
// its residual turned into an estimate of the paper's ζ (docs/estimators.md, Momentum observer).
//
// Invariant: the configuration passed validation and the filter poles a = e^(−K_O T) are fixed
// at configuration. After configuration every member function is noexcept, allocation-free and
// bounded in time, and a call that returns anything but Status::kOk leaves the whole state
// (residual, previous momentum and β, estimate) bit-for-bit as it was.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>

#include "deltaest/config_error.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// Tuning of the momentum observer. Default K_O = 100 1/s per joint (docs/estimators.md, tuning).
template <typename Scalar>
struct MomentumObserverConfig {
  Vec3<Scalar> gain = Vec3<Scalar>::Constant(Scalar(100));  ///< observer gains K_O,i [1/s]

  /// ok(), or the first entry of `gain` that is not finite and positive.
  ConfigError validate() const noexcept { return detail::check_positive("gain", gain); }
};

/// The generalised momentum p = M(θ) θ̇ obeys ṗ = τ − β(θ, θ̇) − d with β = G − Cᵀθ̇ (using
/// Ṁ = C + Cᵀ, which holds for the Delta's C = (m_p + m_b) JᵀJ̇) and d every joint torque the
/// rigid-body model leaves out (friction τ_F, external torques). The residual
///
///     r(t) = K_O [ ∫₀ᵗ (τ − β − r) ds − (p(t) − p(0)) ],     ṙ = K_O (d − r),
///
/// is d seen through first-order lags of bandwidth K_O. Discretised exactly for d held over each
/// sample (τ held, β by the trapezoidal rule), with a = e^(−K_O T):
///
///     d_k = τ − (β_{k−1} + β_k)/2 − (p_k − p_{k−1})/T,     r_k = a r_{k−1} + (1 − a) d_k.
///
/// The paper's ζ = τ − Ī θ̈ (eq. 2) follows from the model's forward dynamics with d ≈ r:
///
///     ζ̂ = τ − Ī M⁻¹ (τ − C θ̇ − G − r),
///
/// which needs no acceleration. The first step only records p and β (the observer starts at
/// rest, r = 0, ζ̂ = τ − Ī M⁻¹(τ − Cθ̇ − G)).
template <typename Scalar>
class MomentumObserver {
 public:
  using Config = MomentumObserverConfig<Scalar>;
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;

  /// The default gains, the Table 2 robot, T = 1 ms.
  MomentumObserver() noexcept { set(Config(), Scalar(kPaperSampleTime)); }

#if defined(__cpp_exceptions)
  /// `config` for `robot` (copied) sampled every `dt` = T [s]. Throws ConfigException naming the
  /// bad field when validate() fails (host code; firmware uses configure()).
  MomentumObserver(const Config& config, const DeltaRobot<Scalar>& robot, Scalar dt)
      : robot_(robot) {
    detail::require(validate(config, dt));
    set(config, dt);
  }
#endif

  /// ok() when `config` and `dt` can build an observer, otherwise the first bad field.
  static ConfigError validate(const Config& config, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_positive_scalar("dt", dt));
  }

  /// Takes `config`, `robot` and `dt` and resets: kInvalidConfig and the observer unchanged when
  /// validate() fails.
  Status configure(const Config& config, const DeltaRobot<Scalar>& robot, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, dt); !e.ok()) return e.status;
    robot_ = robot;
    set(config, dt);
    return Status::kOk;
  }

  /// One sample: `theta` [rad] and `dtheta` [rad/s] measured at t_k, `tau` held over
  /// [t_{k−1}, t_k] [N·m]. Returns kNonFiniteInput for NaN/inf inputs, passes on the status of
  /// DeltaRobot::kinematics (kSingular, kUnreachable, ...) and returns kNumericalFailure when
  /// M is not positive definite or a result is not finite; the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& theta, const V3& dtheta, const V3& tau) noexcept;

  /// A sample whose θ or θ̇ is missing: r and ζ̂ are held, and the next step only records p and
  /// β again (as the first step does), since p − p_prev would span more than one interval.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  void skip() noexcept { started_ = false; }

  /// ζ̂ after the last successful step [N·m] (zero before the first).
  const V3& estimate() const noexcept { return estimate_; }
  /// The residual r, the estimate of the unmodelled joint torque d [N·m].
  const V3& residual() const noexcept { return r_; }
  /// The generalised momentum p = M θ̇ of the last step [kg·m²/s].
  const V3& momentum() const noexcept { return p_prev_; }
  /// Back to rest: the next step starts the observer again.
  void reset() noexcept {
    r_.setZero();
    p_prev_.setZero();
    beta_prev_.setZero();
    estimate_.setZero();
    started_ = false;
  }
  const Config& config() const noexcept { return config_; }
  const DeltaRobot<Scalar>& robot() const noexcept { return robot_; }
  Scalar inertia() const noexcept { return robot_.nominal_inertia(); }  ///< Ī [kg·m²]
  Scalar dt() const noexcept { return dt_; }                             ///< T [s]
  /// The discrete poles a_i = e^(−K_O,i T).
  const V3& poles() const noexcept { return a_; }

  /// Everything step() changes: r, p and β of the last sample, ζ̂ and whether it has started.
  struct State {
    V3 residual, momentum, beta, estimate;
    bool started;
  };
  State state() const noexcept { return {r_, p_prev_, beta_prev_, estimate_, started_}; }
  /// Continues from `s` (from state() of an observer with the same gains, robot and T);
  /// kNonFiniteInput, state unchanged, unless every entry of `s` is finite.
  Status restore(const State& s) noexcept {
    if (!(s.residual.allFinite() && s.momentum.allFinite() && s.beta.allFinite() &&
          s.estimate.allFinite())) {
      return Status::kNonFiniteInput;
    }
    r_ = s.residual;
    p_prev_ = s.momentum;
    beta_prev_ = s.beta;
    estimate_ = s.estimate;
    started_ = s.started;
    return Status::kOk;
  }

 private:
  void set(const Config& config, Scalar dt) noexcept {
    config_ = config;
    dt_ = dt;
    inv_dt_ = Scalar(1) / dt;
    for (int i = 0; i < kJoints; ++i) {
      const double h = double(config.gain(i)) * double(dt);
      a_(i) = Scalar(std::exp(-h));
      one_minus_a_(i) = Scalar(-std::expm1(-h));
    }
    reset();
  }

  DeltaRobot<Scalar> robot_;
  Config config_;
  Scalar dt_ = Scalar(kPaperSampleTime);
  Scalar inv_dt_ = Scalar(1 / kPaperSampleTime);
  V3 a_ = V3::Zero(), one_minus_a_ = V3::Zero();
  V3 r_ = V3::Zero(), p_prev_ = V3::Zero(), beta_prev_ = V3::Zero(), estimate_ = V3::Zero();
  bool started_ = false;
};

template <typename Scalar>
Status MomentumObserver<Scalar>::step(const V3& theta, const V3& dtheta, const V3& tau) noexcept {
  if (!theta.allFinite() || !dtheta.allFinite() || !tau.allFinite()) {
    return Status::kNonFiniteInput;
  }
  KinematicsData<Scalar> kin;
  if (const Status s = robot_.kinematics(theta, dtheta, kin); s != Status::kOk) return s;
  M3 M;
  V3 c_dtheta, G;  // C θ̇ and G
  robot_.rigid_body_terms(theta, dtheta, kin, M, c_dtheta, G);
  const V3 dp = kin.J * dtheta;  // platform velocity ṗ_platform = J θ̇
  const V3 p = M * dtheta;
  const V3 ct_dtheta = robot_.platform_mass() * (kin.Jdot.transpose() * dp);  // Cᵀ θ̇
  const V3 beta = G - ct_dtheta;
  V3 r = r_;
  if (started_) {
    const V3 d = tau - Scalar(0.5) * (beta_prev_ + beta) - (p - p_prev_) * inv_dt_;
    r = (a_.array() * r_.array() + one_minus_a_.array() * d.array()).matrix();
  }
  const Eigen::LLT<M3> llt(M);
  if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
  const V3 zeta = tau - robot_.nominal_inertia() * llt.solve(tau - c_dtheta - G - r);
  if (!zeta.allFinite() || !r.allFinite() || !p.allFinite() || !beta.allFinite()) {
    return Status::kNumericalFailure;
  }
  r_ = r;
  p_prev_ = p;
  beta_prev_ = beta;
  estimate_ = zeta;
  started_ = true;
  return Status::kOk;
}

extern template struct MomentumObserverConfig<double>;
extern template struct MomentumObserverConfig<float>;
extern template class MomentumObserver<double>;
extern template class MomentumObserver<float>;

}  // namespace deltaest
