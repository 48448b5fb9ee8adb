// plant.hpp — the simulated robot: the full nonlinear model of eq. (1) with the friction of
// eq. (36), integrated over one sample with the torque held (zero-order hold), by classical RK4
// with equal substeps or by the adaptive Dormand–Prince 5(4) pair (integrator.hpp).
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "deltaest/format.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/simulation/integrator.hpp"

namespace deltaest {

/// How the plant integrates one sample (docs/simulation.md, "Plant integration").
enum class Integrator : int {
  kRk4,            ///< `substeps` equal classical RK4 steps (the baseline)
  kDormandPrince,  ///< adaptive Dormand–Prince 5(4) with error control (the default)
};

/// Which robot simulate() integrates (docs/simulation.md, "The multibody plant").
enum class PlantKind : int {
  kAnalytic,  ///< the model of eq. (1) with the friction of eq. (36): Plant, below
  kMujoco,    ///< a MuJoCo multibody model with closed chains: deltaest.mujoco_plant (Python)
};

/// How the multibody plant distributes each forearm's mass m_b.
enum class Forearm : int {
  kLumped,   ///< 2/3 at the elbow, 1/3 at the platform, as eq. (1) assumes (exact agreement)
  kUniform,  ///< a uniform rod: a mass distribution eq. (1) does not know
};

/// The plant's settings: which plant, and how it integrates a sample.
template <typename Scalar>
struct PlantConfig {
  PlantKind kind = PlantKind::kAnalytic;
  /// Dormand–Prince: as accurate as RK4 at 100 substeps with 19× fewer model evaluations
  /// (docs/simulation.md, "The adaptive plant").
  Integrator integrator = Integrator::kDormandPrince;
  int substeps = 100;  ///< RK4 steps per sample (h = 10 µs at T = 1 ms); RK4 only
  /// Dormand–Prince only: local error bound per step (DormandPrinceConfig::tolerance).
  Scalar tolerance = DormandPrinceConfig<Scalar>().tolerance;
  /// Dormand–Prince only: step attempts allowed per sample (bounds the time of a sample).
  int max_steps = DormandPrinceConfig<Scalar>().max_steps;
  /// Multibody plant only: the mass distribution of the forearms.
  Forearm forearm = Forearm::kLumped;
  /// Multibody plant only: RK4 steps per sample (h = 50 µs at T = 1 ms; docs/simulation.md,
  /// "The multibody plant", for the accuracy).
  int mujoco_substeps = 20;
  /// Multibody plant only: the constraint acceleration keeps the J̇ q̇ term (the plant adds it
  /// where MuJoCo leaves it out); false takes it out, to measure what it is worth.
  bool jdot = true;
  /// Multibody plant only: time constant of the constraints' stabilisation (MuJoCo's
  /// solref[0]) [s]; 0 = two RK4 steps, the smallest MuJoCo accepts.
  Scalar constraint_timeconst = Scalar(0);

  /// ok() when valid, otherwise the first bad field (its own name: "tolerance", "substeps";
  /// composite configs add the section) and its value.
  ConfigError validate() const noexcept {
    if (kind != PlantKind::kAnalytic && kind != PlantKind::kMujoco) {
      return detail::invalid("kind", double(int(kind)), "analytic or mujoco");
    }
    if (forearm != Forearm::kLumped && forearm != Forearm::kUniform) {
      return detail::invalid("forearm", double(int(forearm)), "lumped or uniform");
    }
    if (mujoco_substeps < 1) {
      return detail::invalid("mujoco_substeps", double(mujoco_substeps), "at least 1");
    }
    if (!detail::is_non_negative(constraint_timeconst)) {
      return detail::invalid("constraint_timeconst", double(constraint_timeconst),
                             detail::kNonNegative);
    }
    if (integrator != Integrator::kRk4 && integrator != Integrator::kDormandPrince) {
      return detail::invalid("integrator", double(int(integrator)), "rk4 or dormand_prince");
    }
    if (substeps < 1) return detail::invalid("substeps", double(substeps), "at least 1");
    return DormandPrinceConfig<Scalar>{tolerance, max_steps}.validate();
  }
};

/// Invariant: (θ, θ̇) is always a state the model accepted; a failed step leaves it unchanged.
template <typename Scalar>
class Plant {
 public:
  using V3 = Vec3<Scalar>;
  using Config = PlantConfig<Scalar>;

  /// Throws std::invalid_argument on dt ≤ 0, ConfigException (one) for an invalid `config`.
  Plant(const DeltaRobot<Scalar>& robot, const Friction<Scalar>& friction, Scalar dt,
        const Config& config)
      : robot_(robot),
        friction_(friction),
        dt_(dt),
        config_(config),
        dopri_(DormandPrinceConfig<Scalar>{config.tolerance, config.max_steps}) {
    if (!(dt > 0)) throw std::invalid_argument("plant: dt must be positive");
    detail::require(detail::in_section(config.validate(), "plant"));
  }

  /// RK4 with `substeps` equal steps per sample of length `dt`. Throws std::invalid_argument on
  /// substeps < 1 or dt ≤ 0.
  Plant(const DeltaRobot<Scalar>& robot, const Friction<Scalar>& friction, Scalar dt, int substeps)
      : Plant(robot, friction, dt, rk4_config(substeps)) {}

  /// Sets the state; kUnreachable/kSingular if the model cannot evaluate it (state unchanged).
  /// The adaptive integrator starts its step-size control afresh.
  Status set_state(const V3& theta, const V3& dtheta) noexcept {
    V3 dd;
    KinematicsData<Scalar> k;
    if (const Status s = robot_.forward_dynamics(theta, dtheta, V3::Zero(), &friction_, dd, k);
        s != Status::kOk) {
      return s;
    }
    theta_ = theta;
    dtheta_ = dtheta;
    dopri_.reset();
    return Status::kOk;
  }

  /// Advances one sample T under the held torque `tau`. RK4: exactly 4·substeps model
  /// evaluations; Dormand–Prince: 1 + 6 per step attempt, at most 1 + 6·max_steps.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const V3& tau) noexcept {
    const auto accel = [this, &tau](const V3& th, const V3& w, V3& a) noexcept {
      KinematicsData<Scalar> k;
      return robot_.forward_dynamics(th, w, tau, &friction_, a, k);
    };
    V3 th = theta_, w = dtheta_;
    const Status s = config_.integrator == Integrator::kRk4
                         ? rk4_interval<Scalar, kJoints>(accel, th, w, dt_, config_.substeps, stats_)
                         : dopri_.advance(accel, th, w, dt_, stats_);
    if (s != Status::kOk) return s;
    theta_ = th;
    dtheta_ = w;
    return Status::kOk;
  }

  /// The simulated robot becomes `params` from now on (a payload picked or placed: the state
  /// θ, θ̇ carries over). kInvalidConfig and nothing changed when `params` fail validation.
  Status set_robot(const DeltaParams<Scalar>& params) noexcept { return robot_.configure(params); }

  /// θ̈ and the kinematics at the current state under torque `tau`.
  Status acceleration(const V3& tau, V3& ddtheta, KinematicsData<Scalar>& kin) const noexcept {
    return robot_.forward_dynamics(theta_, dtheta_, tau, &friction_, ddtheta, kin);
  }

  const V3& theta() const noexcept { return theta_; }
  const V3& dtheta() const noexcept { return dtheta_; }
  const DeltaRobot<Scalar>& robot() const noexcept { return robot_; }
  const Config& config() const noexcept { return config_; }
  /// Model evaluations and steps of every step() since construction.
  const IntegratorStats& stats() const noexcept { return stats_; }

 private:
  static Config rk4_config(int substeps) {
    Config c;
    c.integrator = Integrator::kRk4;
    c.substeps = substeps;
    return c;
  }

  DeltaRobot<Scalar> robot_;
  Friction<Scalar> friction_;
  Scalar dt_;
  Config config_;
  DormandPrince<Scalar, kJoints> dopri_;
  IntegratorStats stats_;
  V3 theta_ = V3::Zero();
  V3 dtheta_ = V3::Zero();
};

// Instantiated once, in cpp/src/simulation.cpp (the deltaest::sim library).
extern template class Plant<double>;
extern template class Plant<float>;

}  // namespace deltaest
