// plant.hpp — the simulated robot: the full nonlinear model of eq. (1) with the friction of
// eq. (36), integrated over one sample with the torque held (zero-order hold) by classical RK4.
#pragma once

#include <stdexcept>

#include "deltaest/model/delta_robot.hpp"

namespace deltaest {

/// Invariant: (θ, θ̇) is always a state the model accepted; a failed step leaves it unchanged.
template <typename Scalar>
class Plant {
 public:
  using V3 = Vec3<Scalar>;

  /// `substeps` equal RK4 steps per sample of length `dt`. Throws std::invalid_argument on
  /// substeps < 1 or dt ≤ 0.
  Plant(const DeltaRobot<Scalar>& robot, const Friction<Scalar>& friction, Scalar dt, int substeps)
      : robot_(robot), friction_(friction), dt_(dt), substeps_(substeps) {
    if (!(dt > 0)) throw std::invalid_argument("plant: dt must be positive");
    if (substeps < 1) throw std::invalid_argument("plant: substeps must be at least 1");
  }

  /// Sets the state; kUnreachable/kSingular if the model cannot evaluate it (state unchanged).
  Status set_state(const V3& theta, const V3& dtheta) noexcept {
    V3 dd;
    KinematicsData<Scalar> k;
    if (const Status s = robot_.forward_dynamics(theta, dtheta, V3::Zero(), &friction_, dd, k);
        s != Status::kOk) {
      return s;
    }
    theta_ = theta;
    dtheta_ = dtheta;
    return Status::kOk;
  }

  /// Advances one sample T under the held torque `tau`: `substeps` RK4 steps of T/substeps.
  /// Real-time safe: no allocation, no exceptions, exactly 4·substeps model evaluations.
  Status step(const V3& tau) noexcept {
    const Scalar h = dt_ / Scalar(substeps_);
    V3 th = theta_, w = dtheta_;
    for (int i = 0; i < substeps_; ++i) {
      V3 a1, a2, a3, a4;
      if (Status s = accel(th, w, tau, a1); s != Status::kOk) return s;
      const V3 w2 = w + (h / 2) * a1;
      if (Status s = accel(th + (h / 2) * w, w2, tau, a2); s != Status::kOk) return s;
      const V3 w3 = w + (h / 2) * a2;
      if (Status s = accel(th + (h / 2) * w2, w3, tau, a3); s != Status::kOk) return s;
      const V3 w4 = w + h * a3;
      if (Status s = accel(th + h * w3, w4, tau, a4); s != Status::kOk) return s;
      th = th + (h / 6) * (w + 2 * w2 + 2 * w3 + w4);
      w = w + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4);
    }
    theta_ = th;
    dtheta_ = w;
    return Status::kOk;
  }

  /// θ̈ and the kinematics at the current state under torque `tau`.
  Status acceleration(const V3& tau, V3& ddtheta, KinematicsData<Scalar>& kin) const noexcept {
    return robot_.forward_dynamics(theta_, dtheta_, tau, &friction_, ddtheta, kin);
  }

  const V3& theta() const noexcept { return theta_; }
  const V3& dtheta() const noexcept { return dtheta_; }
  const DeltaRobot<Scalar>& robot() const noexcept { return robot_; }

 private:
  Status accel(const V3& th, const V3& w, const V3& tau, V3& a) const noexcept {
    KinematicsData<Scalar> k;
    return robot_.forward_dynamics(th, w, tau, &friction_, a, k);
  }

  DeltaRobot<Scalar> robot_;
  Friction<Scalar> friction_;
  Scalar dt_;
  int substeps_;
  V3 theta_ = V3::Zero();
  V3 dtheta_ = V3::Zero();
};

}  // namespace deltaest
