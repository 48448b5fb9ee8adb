// momentum_observer.hpp — the generalised momentum observer (De Luca et al.; Haddadin, De Luca,
// Albu-Schäffer 2017) with its residual turned into an estimate of the paper's ζ
// (docs/estimators.md, Momentum observer): on N joints with the rigid-body model M, C, G from
// the caller (MomentumObserverN), and on the Delta robot's own model of eq. (1)
// (MomentumObserver).
//
// Invariant: the configuration passed validation and the filter poles a = e^(−K_O T) are fixed
// at configuration. After configuration every member function is noexcept, allocation-free and
// bounded in time, and a call that returns anything but Status::kOk leaves the whole state
// (residual, previous momentum and β, estimate) bit-for-bit as it was.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "deltaest/config_error.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// Tuning of the momentum observer of `N` joints (3 by default, the Delta's). Default
/// K_O = 100 1/s per joint (docs/estimators.md, tuning).
template <typename Scalar, int N = kJoints>
struct MomentumObserverConfig {
  JointVec<Scalar, N> gain = JointVec<Scalar, N>::Constant(Scalar(100));  ///< gains K_O,i [1/s]

  /// ok(), or the first entry of `gain` that is not finite and positive.
  ConfigError validate() const noexcept { return detail::check_positive("gain", gain); }
};

/// The generalised momentum observer of any robot of N joints whose rigid-body model the caller
/// evaluates at every sample: M(θ), C(θ, θ̇) (or its products C θ̇ and Cᵀθ̇) and G(θ), for
/// example from pinocchio for a serial arm. The momentum p = M(θ) θ̇ obeys
/// ṗ = τ − β(θ, θ̇) − d with β = G − Cᵀθ̇ (which needs Ṁ = C + Cᵀ, true of any C built from
/// the Christoffel symbols of M) and d every joint torque the model leaves out (friction,
/// external torques). The residual
///
///     r(t) = K_O [ ∫₀ᵗ (τ − β − r) ds − (p(t) − p(0)) ],     ṙ = K_O (d − r),
///
/// is d seen through first-order lags of bandwidth K_O. Discretised exactly for d held over each
/// sample (τ held, β by the trapezoidal rule), with a = e^(−K_O T):
///
///     d_k = τ − (β_{k−1} + β_k)/2 − (p_k − p_{k−1})/T,     r_k = a r_{k−1} + (1 − a) d_k.
///
/// The paper's ζ = τ − Ī θ̈ (eq. 2, one nominal Ī_j per joint) follows from the model's forward
/// dynamics with d ≈ r:
///
///     ζ̂ = τ − Ī M⁻¹ (τ − C θ̇ − G − r),
///
/// which needs no acceleration. The first step only records p and β (the observer starts at
/// rest, r = 0, ζ̂ = τ − Ī M⁻¹(τ − Cθ̇ − G)).
///
/// Invariant: the configuration passed validation and the poles a = e^(−K_O T) are fixed at
/// configuration. After configuration every member function is noexcept, allocation-free and
/// bounded in time, and a call that returns anything but Status::kOk leaves the whole state
/// (residual, previous momentum and β, estimate) bit-for-bit as it was. The library compiles
/// N = 1, 3 and 6 (src/observers.cpp); MomentumObserver below is the Delta's, with its model.
template <typename Scalar, int N = kJoints>
class MomentumObserverN {
 public:
  static constexpr int kJointCount = N;
  using Config = MomentumObserverConfig<Scalar, N>;
  using JVec = JointVec<Scalar, N>;           ///< a per-joint vector (N)
  using JMat = Eigen::Matrix<Scalar, N, N>;  ///< a joint-space matrix (N × N)

  /// The default gains, the Table 2 robot's Ī on every joint, T = 1 ms.
  MomentumObserverN() noexcept {
    set(Config(), JVec::Constant(DeltaRobot<Scalar>().nominal_inertia()),
        Scalar(kPaperSampleTime));
  }

#if defined(__cpp_exceptions)
  /// `config` with the nominal inertia `inertia` = Ī [kg·m²] on every joint, sampled every
  /// `dt` = T [s]. Throws ConfigException naming the bad field when validate() fails (host
  /// code; firmware uses configure()).
  MomentumObserverN(const Config& config, Scalar inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    set(config, JVec::Constant(inertia), dt);
  }
  /// As above with one nominal inertia per joint, `inertia`(j) = Ī_j [kg·m²].
  MomentumObserverN(const Config& config, const JVec& inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    set(config, inertia, dt);
  }
#endif

  /// ok() when the arguments can build an observer, otherwise the first bad field.
  static ConfigError validate(const Config& config, Scalar inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_plant_facts(inertia, dt));
  }
  /// As above with per-joint inertias (a bad one is reported as "inertia"[j]).
  static ConfigError validate(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_positive("inertia", inertia),
                               detail::check_positive_scalar("dt", dt));
  }

  /// Takes the arguments and resets: kInvalidConfig and the observer unchanged when
  /// validate() fails.
  Status configure(const Config& config, Scalar inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    set(config, JVec::Constant(inertia), dt);
    return Status::kOk;
  }
  /// As above with per-joint inertias.
  Status configure(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    set(config, inertia, dt);
    return Status::kOk;
  }

  /// One sample with the model evaluated at the measurement (θ_k, θ̇_k): `dtheta` = θ̇_k
  /// [rad/s], `tau` held over [t_{k−1}, t_k] [N·m], the mass matrix `M` = M(θ_k) [kg·m²], the
  /// Coriolis matrix `C` = C(θ_k, θ̇_k) [kg·m²/s] and the gravity torque `G` = G(θ_k) [N·m].
  /// Returns kNonFiniteInput for NaN/inf inputs, kInvalidInput when M is not symmetric (a
  /// mass matrix of which one triangle was filled in), kNumericalFailure when M is not positive
  /// definite or a result is not finite; the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const JVec& dtheta, const JVec& tau, const JMat& M, const JMat& C,
              const JVec& G) noexcept {
    if (!(dtheta.allFinite() && tau.allFinite() && M.allFinite() && C.allFinite() &&
          G.allFinite())) {
      return Status::kNonFiniteInput;
    }
    return update(dtheta, tau, M, C * dtheta, C.transpose() * dtheta, G);
  }

  /// As step() with C given through its products with θ̇: `c_dtheta` = C θ̇ (the Coriolis and
  /// centrifugal torque) and `ct_dtheta` = Cᵀθ̇ [N·m], for a model that has them cheaper than C.
  Status step_products(const JVec& dtheta, const JVec& tau, const JMat& M, const JVec& c_dtheta,
                       const JVec& ct_dtheta, const JVec& G) noexcept {
    if (!(dtheta.allFinite() && tau.allFinite() && M.allFinite() && c_dtheta.allFinite() &&
          ct_dtheta.allFinite() && G.allFinite())) {
      return Status::kNonFiniteInput;
    }
    return update(dtheta, tau, M, c_dtheta, ct_dtheta, G);
  }

  /// A sample whose θ or θ̇ is missing: r and ζ̂ are held, and the next step only records p and
  /// β again (as the first step does), since p − p_prev would span more than one interval.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  void skip() noexcept { started_ = false; }

  /// ζ̂ after the last successful step [N·m] (zero before the first).
  const JVec& estimate() const noexcept { return estimate_; }
  /// The residual r, the estimate of the unmodelled joint torque d [N·m].
  const JVec& residual() const noexcept { return r_; }
  /// The generalised momentum p = M θ̇ of the last step [kg·m²/s].
  const JVec& momentum() const noexcept { return p_prev_; }
  /// Back to rest: the next step starts the observer again.
  void reset() noexcept {
    r_.setZero();
    p_prev_.setZero();
    beta_prev_.setZero();
    estimate_.setZero();
    started_ = false;
  }
  const Config& config() const noexcept { return config_; }
  /// Ī [kg·m²] of the first joint: the Ī of an observer built from one inertia (the Delta's).
  Scalar inertia() const noexcept { return inertia_(0); }
  const JVec& inertias() const noexcept { return inertia_; }  ///< Ī_j of every joint [kg·m²]
  Scalar dt() const noexcept { return dt_; }                   ///< T [s]
  /// The discrete poles a_i = e^(−K_O,i T).
  const JVec& poles() const noexcept { return a_; }

  /// Everything a step changes: r, p and β of the last sample, ζ̂ and whether it has started.
  struct State {
    JVec residual, momentum, beta, estimate;
    bool started;
  };
  State state() const noexcept { return {r_, p_prev_, beta_prev_, estimate_, started_}; }
  /// Continues from `s` (from state() of an observer with the same gains, inertias and T);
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

  /// The largest |M_ij − M_ji| step() accepts, relative to max |M_ij|: rounding of a symmetric
  /// model, not a matrix of which only one triangle was filled in.
  static constexpr Scalar kSymmetryTolerance = Scalar(1000) * std::numeric_limits<Scalar>::epsilon();

 private:
  template <typename>
  friend class MomentumObserver;

  /// The step after the input checks (finite inputs; the model's terms computed from them may
  /// still overflow, which is kNumericalFailure).
  Status update(const JVec& dtheta, const JVec& tau, const JMat& M, const JVec& c_dtheta,
                const JVec& ct_dtheta, const JVec& G) noexcept;

  void set(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    config_ = config;
    inertia_ = inertia;
    dt_ = dt;
    inv_dt_ = Scalar(1) / dt;
    for (int i = 0; i < N; ++i) {
      const double h = double(config.gain(i)) * double(dt);
      a_(i) = Scalar(std::exp(-h));
      one_minus_a_(i) = Scalar(-std::expm1(-h));
    }
    reset();
  }

  Config config_;
  JVec inertia_ = JVec::Ones();
  Scalar dt_ = Scalar(kPaperSampleTime);
  Scalar inv_dt_ = Scalar(1 / kPaperSampleTime);
  JVec a_ = JVec::Zero(), one_minus_a_ = JVec::Zero();
  JVec r_ = JVec::Zero(), p_prev_ = JVec::Zero(), beta_prev_ = JVec::Zero(),
       estimate_ = JVec::Zero();
  bool started_ = false;
};

template <typename Scalar, int N>
Status MomentumObserverN<Scalar, N>::update(const JVec& dtheta, const JVec& tau, const JMat& M,
                                            const JVec& c_dtheta, const JVec& ct_dtheta,
                                            const JVec& G) noexcept {
  if (!(M.allFinite() && c_dtheta.allFinite() && ct_dtheta.allFinite() && G.allFinite())) {
    return Status::kNumericalFailure;  // the model's terms overflowed
  }
  if ((M - M.transpose()).cwiseAbs().maxCoeff() > kSymmetryTolerance * M.cwiseAbs().maxCoeff()) {
    return Status::kInvalidInput;
  }
  const JVec p = M * dtheta;
  const JVec beta = G - ct_dtheta;
  JVec r = r_;
  if (started_) {
    const JVec d = tau - Scalar(0.5) * (beta_prev_ + beta) - (p - p_prev_) * inv_dt_;
    r = (a_.array() * r_.array() + one_minus_a_.array() * d.array()).matrix();
  }
  const Eigen::LLT<JMat> llt(M);
  if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
  const JVec zeta = tau - inertia_.cwiseProduct(llt.solve(tau - c_dtheta - G - r));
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

/// The momentum observer on the Delta robot's own model of eq. (1): M = Ī·1 + (m_p + m_b) JᵀJ,
/// C θ̇ = (m_p + m_b) Jᵀ J̇ θ̇, Cᵀθ̇ = (m_p + m_b) J̇ᵀ J θ̇ (so Ṁ = C + Cᵀ holds) and G, evaluated
/// at every measured (θ, θ̇) and passed to MomentumObserverN<Scalar, 3>, whose equations and
/// guarantees it shares; Ī is the robot's nominal inertia.
template <typename Scalar>
class MomentumObserver {
 public:
  static constexpr int kJointCount = kJoints;
  using Config = MomentumObserverConfig<Scalar>;
  using Core = MomentumObserverN<Scalar, kJoints>;
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;
  using State = typename Core::State;

  /// The default gains, the Table 2 robot, T = 1 ms.
  MomentumObserver() noexcept = default;

#if defined(__cpp_exceptions)
  /// `config` for `robot` (copied) sampled every `dt` = T [s]. Throws ConfigException naming the
  /// bad field when validate() fails (host code; firmware uses configure()).
  MomentumObserver(const Config& config, const DeltaRobot<Scalar>& robot, Scalar dt)
      : robot_(robot) {
    detail::require(validate(config, dt));
    core_.set(config, V3::Constant(robot.nominal_inertia()), dt);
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
    // The robot's Ī as it is (a validated robot may still have an Ī that overflows): the
    // core's own check of a caller's inertia does not apply.
    core_.set(config, V3::Constant(robot.nominal_inertia()), dt);
    return Status::kOk;
  }

  /// One sample: `theta` [rad] and `dtheta` [rad/s] measured at t_k, `tau` held over
  /// [t_{k−1}, t_k] [N·m]. Returns kNonFiniteInput for NaN/inf inputs, passes on the status of
  /// DeltaRobot::kinematics (kSingular, kUnreachable, ...) and returns kNumericalFailure when
  /// M is not positive definite or a result is not finite; the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& theta, const V3& dtheta, const V3& tau) noexcept;

  /// A sample whose θ or θ̇ is missing (MomentumObserverN::skip).
  void skip() noexcept { core_.skip(); }

  const V3& estimate() const noexcept { return core_.estimate(); }  ///< ζ̂ [N·m]
  const V3& residual() const noexcept { return core_.residual(); }  ///< r, the estimate of d
  const V3& momentum() const noexcept { return core_.momentum(); }  ///< p = M θ̇ [kg·m²/s]
  void reset() noexcept { core_.reset(); }  ///< back to rest
  const Config& config() const noexcept { return core_.config(); }
  const DeltaRobot<Scalar>& robot() const noexcept { return robot_; }
  Scalar inertia() const noexcept { return core_.inertia(); }  ///< Ī [kg·m²]
  Scalar dt() const noexcept { return core_.dt(); }            ///< T [s]
  const V3& poles() const noexcept { return core_.poles(); }   ///< a_i = e^(−K_O,i T)
  /// The observer on the model the robot evaluates (its equations, state and guarantees).
  const Core& core() const noexcept { return core_; }

  State state() const noexcept { return core_.state(); }
  /// MomentumObserverN::restore: from state() of an observer with the same gains, robot and T.
  Status restore(const State& s) noexcept { return core_.restore(s); }

 private:
  DeltaRobot<Scalar> robot_;
  Core core_;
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
  const V3 ct_dtheta = robot_.platform_mass() * (kin.Jdot.transpose() * dp);  // Cᵀ θ̇
  return core_.update(dtheta, tau, M, c_dtheta, ct_dtheta, G);
}

extern template struct MomentumObserverConfig<double>;
extern template struct MomentumObserverConfig<float>;
extern template struct MomentumObserverConfig<double, 1>;
extern template struct MomentumObserverConfig<float, 1>;
extern template struct MomentumObserverConfig<double, 6>;
extern template struct MomentumObserverConfig<float, 6>;
extern template class MomentumObserverN<double, 1>;
extern template class MomentumObserverN<double, 3>;
extern template class MomentumObserverN<double, 6>;
extern template class MomentumObserverN<float, 1>;
extern template class MomentumObserverN<float, 3>;
extern template class MomentumObserverN<float, 6>;
extern template class MomentumObserver<double>;
extern template class MomentumObserver<float>;

}  // namespace deltaest
