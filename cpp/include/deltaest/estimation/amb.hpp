// amb.hpp — the acceleration-measurement-based (AMB) estimator of paper eqs. (32)–(33).
//
// Invariant: holds a copy of a validated robot model; a step that returns anything but
// Status::kOk leaves the estimate as it was.
#pragma once

#include <Eigen/LU>

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// ζ̂ = τ − Ī J⁻¹(a − J̇ θ̇) (eq. 33), with a = p̈ = J θ̈ + J̇ θ̇ (eq. 32) the platform
/// acceleration measured by an accelerometer, and J, J̇ from the robot model at (θ, θ̇).
template <typename Scalar>
class Amb {
 public:
  using V3 = Vec3<Scalar>;

  /// The estimator for the Table 2 robot.
  Amb() noexcept {}
  /// Stores a copy of `robot` (valid by its own invariant); Ī is robot.nominal_inertia().
  explicit Amb(const DeltaRobot<Scalar>& robot) noexcept : robot_(robot) {}

  /// Uses `robot` from now on and sets the estimate back to zero. Always kOk: a DeltaRobot is
  /// valid by construction (the same signature as the other estimators' configure()).
  Status configure(const DeltaRobot<Scalar>& robot) noexcept {
    robot_ = robot;
    reset();
    return Status::kOk;
  }

  /// One sample: `theta` [rad], `dtheta` [rad/s], `accel` = p̈ in the base frame [m/s²],
  /// `tau` [N·m]. J θ̈ = a − J̇ θ̇ is solved by LU with partial pivoting. Returns kNonFiniteInput
  /// for NaN/inf inputs and passes on kSingular / kUnreachable / kNumericalFailure from
  /// DeltaRobot::kinematics; the estimate is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& theta, const V3& dtheta, const V3& accel, const V3& tau) noexcept;

  /// ζ̂ after the last successful step [N·m] (zero before the first).
  const V3& estimate() const noexcept { return estimate_; }
  void reset() noexcept { estimate_.setZero(); }
  const DeltaRobot<Scalar>& robot() const noexcept { return robot_; }

  /// Everything step() changes: the last estimate.
  struct State {
    V3 estimate;
  };
  State state() const noexcept { return {estimate_}; }
  /// Continues from `s`; kNonFiniteInput, state unchanged, unless `s` is finite.
  Status restore(const State& s) noexcept {
    if (!s.estimate.allFinite()) return Status::kNonFiniteInput;
    estimate_ = s.estimate;
    return Status::kOk;
  }

 private:
  DeltaRobot<Scalar> robot_;
  V3 estimate_ = V3::Zero();
};

template <typename Scalar>
Status Amb<Scalar>::step(const V3& theta, const V3& dtheta, const V3& accel,
                         const V3& tau) noexcept {
  if (!theta.allFinite() || !dtheta.allFinite() || !accel.allFinite() || !tau.allFinite()) {
    return Status::kNonFiniteInput;
  }
  KinematicsData<Scalar> kin;
  if (const Status s = robot_.kinematics(theta, dtheta, kin); s != Status::kOk) return s;
  const Eigen::PartialPivLU<Mat3<Scalar>> lu(kin.J);
  const V3 ddtheta = lu.solve(accel - kin.Jdot * dtheta);
  const V3 zeta = tau - robot_.nominal_inertia() * ddtheta;
  if (!zeta.allFinite()) return Status::kNumericalFailure;
  estimate_ = zeta;
  return Status::kOk;
}

extern template class Amb<double>;
extern template class Amb<float>;

}  // namespace deltaest
