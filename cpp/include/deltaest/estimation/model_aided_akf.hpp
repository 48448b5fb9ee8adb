// model_aided_akf.hpp — the paper's AKF with the known part of ζ predicted from the robot model
// (the rigid-body terms of eq. (1) and, when given, a friction model of eq. (36)), so that its
// random walk only follows what the model leaves out (docs/estimators.md, Model-aided AKF).
//
// Invariant: the AKF configuration, the sample time and the friction model passed validation.
// After configuration every member function is noexcept, allocation-free and bounded in time,
// and a step that returns anything but Status::kOk leaves the whole state (the inner AKF, the
// cached model terms, the estimate) bit-for-bit as it was.
#pragma once

#include <Eigen/Cholesky>

#include "deltaest/config_error.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// With the model's forward dynamics θ̈_m = M⁻¹(τ − C θ̇ − G − τ̂_F), the paper's ζ = τ − Ī θ̈
/// splits into a known part and a remainder:
///
///     ζ = ζ_m + ζ_r,   ζ_m = τ − Ī θ̈_m,   ζ_r = Ī M⁻¹ d,
///
/// d being every joint torque the model leaves out (τ_F − τ̂_F, external torques). The inner AKF
/// of eqs. (8)–(23), (23R) runs unchanged on the state [θ, θ̇, ζ_r] with the input u' = τ − ζ_m = Ī θ̈_m
/// in place of τ, so its prediction θ̇⁻ = θ̇ + (T/Ī)(u' − ζ_r) is the model's, and its random
/// walk follows only ζ_r. The model is evaluated at the filter's posterior (θ̂, θ̂̇) of the last
/// sample, with the torque held over the next interval; the output is ζ̂ = ζ_m(x̂, τ) + ζ̂_r at
/// the same posterior. Before the first step ζ_m = 0 (the first prediction is the plain AKF's).
template <typename Scalar>
class ModelAidedAkf {
 public:
  using Config = AkfConfig<Scalar>;
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;

  /// Table 4's AKF on the Table 2 robot, T = 1 ms, no friction model.
  ModelAidedAkf() noexcept { reset(); }

#if defined(__cpp_exceptions)
  /// Throws ConfigException when `config` or `dt` is invalid. `friction` (copied) may be null:
  /// the rigid-body terms alone are predicted then.
  ModelAidedAkf(const Config& config, const DeltaRobot<Scalar>& robot, Scalar dt,
                const Friction<Scalar>* friction = nullptr)
      : akf_(config, robot.nominal_inertia(), dt), robot_(robot) {
    set_friction(friction);
    reset();
  }
#endif

  /// ok() when the arguments can build the filter: Akf::validate with Ī = robot.nominal_inertia().
  static ConfigError validate(const Config& config, const DeltaRobot<Scalar>& robot,
                              Scalar dt) noexcept {
    return Akf<Scalar>::validate(config, robot.nominal_inertia(), dt);
  }

  /// Takes the arguments and resets: kInvalidConfig and the filter unchanged when validate()
  /// fails. `friction` (copied) may be null.
  Status configure(const Config& config, const DeltaRobot<Scalar>& robot, Scalar dt,
                   const Friction<Scalar>* friction = nullptr) noexcept {
    if (const ConfigError e = validate(config, robot, dt); !e.ok()) return e.status;
    akf_.configure(config, robot.nominal_inertia(), dt);
    robot_ = robot;
    set_friction(friction);
    reset();
    return Status::kOk;
  }

  /// One sample: `z` = [θ_m; θ̇_m] at t_k [rad, rad/s], `u` = τ held over [t_{k−1}, t_k] [N·m].
  /// Returns kNonFiniteInput for NaN/inf inputs, kNumericalFailure when the model's input u'
  /// overflows, the inner AKF's status, or that of the model evaluation at the new posterior
  /// (kSingular, kUnreachable, kNumericalFailure); the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const MeasVec<Scalar>& z, const V3& u) noexcept { return advance(&z, u); }

  /// A dropped sample: the inner AKF predicts only (Akf::predict with u' = Ī θ̈_m) and the model
  /// is evaluated at the prediction, which stands in for the posterior. Statuses and the
  /// unchanged state on failure as step(). Real-time safe: no allocation, no exceptions,
  /// bounded time.
  Status predict(const V3& u) noexcept { return advance(nullptr, u); }

  /// ζ̂ = ζ_m + ζ̂_r after the last successful step [N·m] (zero before the first).
  const V3& estimate() const noexcept { return estimate_; }
  /// ζ_m of the last step, the model's part [N·m].
  const V3& model_part() const noexcept { return model_part_; }
  /// ζ̂_r, the inner AKF's estimate of what the model leaves out [N·m].
  V3 remainder() const noexcept { return akf_.estimate(); }
  const Akf<Scalar>& akf() const noexcept { return akf_; }
  const Config& config() const noexcept { return akf_.config(); }
  const DeltaRobot<Scalar>& robot() const noexcept { return robot_; }
  Scalar inertia() const noexcept { return akf_.inertia(); }  ///< Ī [kg·m²]
  Scalar dt() const noexcept { return akf_.dt(); }            ///< T [s]
  bool has_friction() const noexcept { return has_friction_; }
  const Friction<Scalar>& friction() const noexcept { return friction_; }

  /// Everything step() changes: the inner AKF's state, the model terms of the last posterior
  /// (w = Ī M⁻¹, n = C θ̇ + G + τ̂_F), ζ_m and ζ̂.
  struct State {
    AkfState<Scalar> akf;
    M3 w;
    V3 n, model_part, estimate;
  };
  State state() const noexcept { return {akf_.state(), w_, n_, model_part_, estimate_}; }
  /// Continues from `s` (from state() of a filter with the same configuration, robot, T and
  /// friction model); kNonFiniteInput, state unchanged, unless every entry of `s` is finite.
  Status restore(const State& s) noexcept {
    const AkfState<Scalar>& a = s.akf;
    if (!detail::all_finite(a.x, a.P, a.q, a.r, a.e_bar, a.omega_bar, s.w, s.n, s.model_part,
                            s.estimate)) {
      return Status::kNonFiniteInput;
    }
    if (const Status st = akf_.restore(a); st != Status::kOk) return st;
    w_ = s.w;
    n_ = s.n;
    model_part_ = s.model_part;
    estimate_ = s.estimate;
    return Status::kOk;
  }

  /// Back to the AKF's initial values; the model part starts at zero again.
  void reset() noexcept {
    akf_.reset();
    w_.setIdentity();
    n_.setZero();
    model_part_.setZero();
    estimate_.setZero();
  }

 private:
  /// step() with `z`, predict() without.
  Status advance(const MeasVec<Scalar>* z, const V3& u) noexcept;

  void set_friction(const Friction<Scalar>* friction) noexcept {
    has_friction_ = friction != nullptr;
    if (has_friction_) friction_ = *friction;
  }

  Akf<Scalar> akf_;
  DeltaRobot<Scalar> robot_;
  Friction<Scalar> friction_;
  bool has_friction_ = false;
  M3 w_ = M3::Identity();  ///< Ī M⁻¹ at the last posterior (I before the first step)
  V3 n_ = V3::Zero();      ///< C θ̇ + G + τ̂_F at the last posterior (0 before the first step)
  V3 model_part_ = V3::Zero();
  V3 estimate_ = V3::Zero();
};

template <typename Scalar>
Status ModelAidedAkf<Scalar>::advance(const MeasVec<Scalar>* z, const V3& u) noexcept {
  if ((z != nullptr && !z->allFinite()) || !u.allFinite()) return Status::kNonFiniteInput;
  // u' = Ī θ̈_m = Ī M⁻¹ (u − C θ̇ − G − τ̂_F), the model at the previous posterior.
  const V3 u_model = w_ * (u - n_);
  // Finite inputs, a result that overflows: the model's failure, not the input's.
  if (!u_model.allFinite()) return Status::kNumericalFailure;
  Akf<Scalar> akf = akf_;
  if (const Status s = z != nullptr ? akf.step(*z, u_model) : akf.predict(u_model);
      s != Status::kOk) {
    return s;
  }
  const V3 theta = akf.x().template head<kJoints>();
  const V3 dtheta = akf.x().template segment<kJoints>(kJoints);
  KinematicsData<Scalar> kin;
  if (const Status s = robot_.kinematics(theta, dtheta, kin); s != Status::kOk) return s;
  M3 M;
  V3 c_dtheta, G;
  robot_.rigid_body_terms(theta, dtheta, kin, M, c_dtheta, G);
  V3 n = c_dtheta + G;
  if (has_friction_) n += friction_.torque(dtheta);
  const Eigen::LLT<M3> llt(M);
  if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
  // Ī M⁻¹ column by column: Eigen's solve with a matrix right-hand side goes through its
  // blocked triangular solver, which references malloc (a link error on the heap-free firmware).
  M3 w;
  for (int j = 0; j < kJoints; ++j) {
    w.col(j) = robot_.nominal_inertia() * llt.solve(V3::Unit(j));
  }
  const V3 model_part = u - w * (u - n);
  const V3 estimate = model_part + akf.estimate();
  if (!w.allFinite() || !n.allFinite() || !estimate.allFinite()) return Status::kNumericalFailure;
  akf_ = akf;
  w_ = w;
  n_ = n;
  model_part_ = model_part;
  estimate_ = estimate;
  return Status::kOk;
}

extern template class ModelAidedAkf<double>;
extern template class ModelAidedAkf<float>;

}  // namespace deltaest
