// eso.hpp — the linear extended state observer (ESO) of active disturbance rejection control,
// per joint, with Gao's bandwidth parameterisation (one observer bandwidth ω_o, b₀ = 1/Ī) and
// discretised as a current observer (Miklosovic, Radke, Gao 2006): the measurement of sample k
// corrects the prediction to sample k (docs/estimators.md, ESO).
//
// Invariant: the configuration passed validation; the gains and the transition coefficients are
// fixed at configuration. After configuration every member function is noexcept,
// allocation-free and bounded in time, and a step that returns anything but Status::kOk leaves
// the state (θ̂, θ̂̇, ζ̂ and whether the observer has started) as it was.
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

/// Tuning of the ESO of `N` joints (3 by default). Default ω_o = 200 rad/s per joint
/// (docs/estimators.md, tuning).
template <typename Scalar, int N = kJoints>
struct EsoConfig {
  JointVec<Scalar, N> bandwidth = JointVec<Scalar, N>::Constant(Scalar(200));  ///< ω_o,i [rad/s]

  /// ok(), or the first entry of `bandwidth` that is not finite and positive.
  ConfigError validate() const noexcept { return detail::check_positive("bandwidth", bandwidth); }
};

/// Per joint, the extended state x = [θ, θ̇, ζ] of the nominal model Ī θ̈ + ζ = τ (eq. 2) with ζ
/// constant over a sample, discretised exactly (zero-order hold on τ):
///
///     x⁻ = Φ x + Γ τ,   Φ = [1  T  −T²/(2Ī)],   Γ = [T²/(2Ī)],
///                           [0  1  −T/Ī    ]        [T/Ī    ]
///                           [0  0   1      ]        [0      ]
///     x  = x⁻ + L (θ_m − θ⁻)                                  (current observer, H = [1 0 0])
///
/// with L = [1 − β³, 3(1 − β)²(1 + β)/(2T), −Ī(1 − β)³/T²], β = e^(−ω_o T). The estimation
/// error obeys e_k = (I − L H) Φ e_{k−1}, whose three eigenvalues are all β: the discrete image
/// of Gao's continuous triple pole at −ω_o. Only θ is measured. The first step sets
/// x = [θ_m, 0, 0] (the robot starts at rest; an initial θ error would otherwise enter ζ̂
/// multiplied by Ī(1 − β)³/T²).
///
/// Any number of joints: the joint count N is the last template parameter, 3 by default
/// (`Eso<S>` is the Delta's), with one Ī_j per joint (or one Ī for all); the library compiles
/// N = 1, 3, 6 (src/observers.cpp).
template <typename Scalar, int N = kJoints>
class Eso {
 public:
  static constexpr int kJointCount = N;
  using Config = EsoConfig<Scalar, N>;
  using JVec = JointVec<Scalar, N>;  ///< a per-joint vector (N)
  using V3 = JVec;                   ///< the name of the three-joint observer's vector
  using Gain = Eigen::Matrix<Scalar, 3, 1>;

  /// The default bandwidth, Ī of the Table 2 robot on every joint, T = 1 ms.
  Eso() noexcept {
    set(Config(), JVec::Constant(DeltaRobot<Scalar>().nominal_inertia()),
        Scalar(kPaperSampleTime));
  }

#if defined(__cpp_exceptions)
  /// `config` for a joint inertia `inertia` = Ī [kg·m²] sampled every `dt` = T [s]. Throws
  /// ConfigException naming the bad field when validate() fails (host code; firmware uses
  /// configure()).
  Eso(const Config& config, Scalar inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    set(config, JVec::Constant(inertia), dt);
  }
  /// As above with one nominal inertia per joint, `inertia`(j) = Ī_j [kg·m²].
  Eso(const Config& config, const JVec& inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    set(config, inertia, dt);
  }
#endif

  /// ok() when `config`, `inertia` and `dt` can build an observer, otherwise the first bad field
  /// ("inertia" and "dt" for the plant facts).
  static ConfigError validate(const Config& config, Scalar inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_plant_facts(inertia, dt));
  }
  /// As above with per-joint inertias (a bad one is reported as "inertia"[j]).
  static ConfigError validate(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_positive("inertia", inertia),
                               detail::check_positive_scalar("dt", dt));
  }

  /// Takes the arguments and resets: kInvalidConfig and the observer unchanged when validate()
  /// fails.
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

  /// One sample: `theta` = θ_m at t_k [rad], `tau` held over [t_{k−1}, t_k] [N·m]. Returns
  /// kNonFiniteInput for NaN/inf inputs and kNumericalFailure for a non-finite result; the
  /// state is then unchanged. Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& theta, const V3& tau) noexcept;

  /// A sample whose θ_m is missing: prediction only, x = Φ x + Γ τ (nothing happens before the
  /// first step). Returns kNonFiniteInput for a non-finite `tau` and kNumericalFailure for a
  /// non-finite result; the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status predict(const V3& tau) noexcept;

  /// ζ̂ [N·m] (zero before the first step).
  const V3& estimate() const noexcept { return zeta_; }
  const V3& theta() const noexcept { return theta_; }    ///< θ̂ [rad]
  const V3& dtheta() const noexcept { return dtheta_; }  ///< θ̂̇ [rad/s]
  /// The current-observer gain L = [l_θ, l_θ̇, l_ζ] of joint i.
  Gain gain(int i) const noexcept { return Gain(l_theta_(i), l_dtheta_(i), l_zeta_(i)); }
  /// The transition matrix Φ of joint `i` (the same for every joint of equal Ī).
  Mat3<Scalar> transition(int i = 0) const noexcept {
    Mat3<Scalar> phi;
    phi << Scalar(1), dt_, -half_t2_over_i_(i), Scalar(0), Scalar(1), -t_over_i_(i), Scalar(0),
        Scalar(0), Scalar(1);
    return phi;
  }
  void reset() noexcept {
    theta_.setZero();
    dtheta_.setZero();
    zeta_.setZero();
    started_ = false;
  }
  const Config& config() const noexcept { return config_; }
  /// Ī [kg·m²] of the first joint: the Ī of an observer built from one inertia (the Delta's).
  Scalar inertia() const noexcept { return inertia_(0); }
  const JVec& inertias() const noexcept { return inertia_; }  ///< Ī_j of every joint [kg·m²]
  Scalar dt() const noexcept { return dt_; }            ///< T [s]

  /// Everything step() changes: θ̂, θ̂̇, ζ̂ and whether the observer has started.
  struct State {
    V3 theta, dtheta, estimate;
    bool started;
  };
  State state() const noexcept { return {theta_, dtheta_, zeta_, started_}; }
  /// Continues from `s` (from state() of an ESO with the same bandwidths, Ī and T);
  /// kNonFiniteInput, state unchanged, unless every entry of `s` is finite.
  Status restore(const State& s) noexcept {
    if (!(s.theta.allFinite() && s.dtheta.allFinite() && s.estimate.allFinite())) {
      return Status::kNonFiniteInput;
    }
    theta_ = s.theta;
    dtheta_ = s.dtheta;
    zeta_ = s.estimate;
    started_ = s.started;
    return Status::kOk;
  }

 private:
  void set(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    config_ = config;
    inertia_ = inertia;
    dt_ = dt;
    for (int i = 0; i < N; ++i) {
      t_over_i_(i) = dt / inertia(i);
      half_t2_over_i_(i) = dt * dt / (2 * inertia(i));
      // In double: 1 − β = −expm1(−ω_o T) keeps its digits for small ω_o T.
      const double t = double(dt), beta = std::exp(-double(config.bandwidth(i)) * t);
      const double omb = -std::expm1(-double(config.bandwidth(i)) * t);
      l_theta_(i) = Scalar(1 - beta * beta * beta);
      l_dtheta_(i) = Scalar(1.5 * omb * omb * (1 + beta) / t);
      l_zeta_(i) = Scalar(-double(inertia(i)) * omb * omb * omb / (t * t));
    }
    reset();
  }

  Config config_;
  JVec inertia_ = JVec::Ones();
  Scalar dt_ = Scalar(kPaperSampleTime);
  JVec t_over_i_ = JVec::Zero(), half_t2_over_i_ = JVec::Zero();
  V3 l_theta_ = V3::Zero(), l_dtheta_ = V3::Zero(), l_zeta_ = V3::Zero();
  V3 theta_ = V3::Zero(), dtheta_ = V3::Zero(), zeta_ = V3::Zero();
  bool started_ = false;
};

template <typename Scalar, int N>
Status Eso<Scalar, N>::step(const V3& theta, const V3& tau) noexcept {
  if (!theta.allFinite() || !tau.allFinite()) return Status::kNonFiniteInput;
  if (!started_) {
    theta_ = theta;
    dtheta_.setZero();
    zeta_.setZero();
    started_ = true;
    return Status::kOk;
  }
  const V3 net = tau - zeta_;
  const V3 theta_m = theta_ + dt_ * dtheta_ + half_t2_over_i_.cwiseProduct(net);
  const V3 dtheta_m = dtheta_ + t_over_i_.cwiseProduct(net);
  const V3 e = theta - theta_m;
  const V3 th = theta_m + l_theta_.cwiseProduct(e);
  const V3 dth = dtheta_m + l_dtheta_.cwiseProduct(e);
  const V3 z = zeta_ + l_zeta_.cwiseProduct(e);
  if (!th.allFinite() || !dth.allFinite() || !z.allFinite()) return Status::kNumericalFailure;
  theta_ = th;
  dtheta_ = dth;
  zeta_ = z;
  return Status::kOk;
}

template <typename Scalar, int N>
Status Eso<Scalar, N>::predict(const V3& tau) noexcept {
  if (!tau.allFinite()) return Status::kNonFiniteInput;
  if (!started_) return Status::kOk;
  const V3 net = tau - zeta_;
  const V3 th = theta_ + dt_ * dtheta_ + half_t2_over_i_.cwiseProduct(net);
  const V3 dth = dtheta_ + t_over_i_.cwiseProduct(net);
  if (!th.allFinite() || !dth.allFinite()) return Status::kNumericalFailure;
  theta_ = th;
  dtheta_ = dth;
  return Status::kOk;
}

extern template struct EsoConfig<double, 1>;
extern template struct EsoConfig<double, 3>;
extern template struct EsoConfig<double, 6>;
extern template struct EsoConfig<float, 1>;
extern template struct EsoConfig<float, 3>;
extern template struct EsoConfig<float, 6>;
extern template class Eso<double, 1>;
extern template class Eso<double, 3>;
extern template class Eso<double, 6>;
extern template class Eso<float, 1>;
extern template class Eso<float, 3>;
extern template class Eso<float, 6>;

}  // namespace deltaest
