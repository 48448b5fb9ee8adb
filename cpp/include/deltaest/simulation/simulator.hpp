// simulator.hpp — the closed-loop experiment of docs/simulation.md run entirely in C++: plant,
// sensors, the three estimators side by side, the PD controller and the adaptive compensation.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "deltaest/control/control_loop.hpp"
#include "deltaest/simulation/drive.hpp"
#include "deltaest/simulation/external_plant.hpp"
#include "deltaest/simulation/faults.hpp"
#include "deltaest/simulation/noise.hpp"
#include "deltaest/simulation/plant.hpp"
#include "deltaest/simulation/sensors.hpp"
#include "deltaest/simulation/trajectory.hpp"

namespace deltaest {

/// Everything one experiment needs. The sample time `dt` and the model robot (hence Ī) are given
/// to the control loop beside its tuning `control`.
template <typename Scalar>
struct SimulationConfig {
  DeltaParams<Scalar> robot;  ///< the plant: the robot that is actually simulated
  /// The controller's model of the robot (docs/simulation.md, "Model mismatch"): its kinematics
  /// plan θ_d and serve the AMB, its nominal inertia Ī serves all three estimators and defines
  /// the true ζ = τ − Ī θ̈ of eq. (2). Empty (the default): the plant's own parameters.
  std::optional<DeltaParams<Scalar>> model;
  FrictionParams<Scalar> friction;
  ControlLoopConfig<Scalar> control;
  bool compensate_true = false;  ///< feed the true ζ (the ideal estimator) instead
  /// The model-aided AKF predicts the torque of `friction` (the plant's, known exactly) beside
  /// the rigid-body terms; false: the rigid-body terms only.
  bool akf_model_friction = true;
  SensorConfig<Scalar> sensors;
  DriveConfig<Scalar> drive;  ///< actuation delay, torque noise, a payload change (all off)
  TrajectoryConfig<Scalar> trajectory;
  Scalar duration = Scalar(10);  ///< [s]
  Scalar dt = Scalar(1e-3);      ///< sample time T [s]
  PlantConfig<Scalar> plant;     ///< how the plant integrates a sample (Dormand–Prince, ε = 1e-8)
  std::uint64_t seed = 1;        ///< of the sensor noise, and (offset) of the fault draws
  FaultConfig<Scalar> faults;    ///< the injected faults (faults.hpp), all off by default
  /// Record every m-th sample (m ≥ 1; 1, the default: every sample). The run itself and its
  /// metrics still take every sample: SimulationResult's block statistics cover the samples
  /// between two recorded ones (docs/simulation.md, "Long runs").
  std::int64_t record_every = 1;

  /// The rows of the record, ceil(samples()/record_every) (0 for an invalid config).
  long long recorded_samples() const noexcept {
    const long long n = samples();
    return record_every >= 1 ? (n + record_every - 1) / record_every : 0;
  }

  /// The number of samples of the run, round(duration/dt) (≥ 1 for a valid config; 0 when
  /// either is not finite and positive).
  long long samples() const noexcept {
    const double n = double(duration / dt);  // as the run counts them, in Scalar
    return n >= 0.5 && n < 9e18 ? std::llround(n) : 0;
  }

  /// The plant's parameters after the payload change of `drive`.
  DeltaParams<Scalar> robot_after_payload_change() const noexcept {
    DeltaParams<Scalar> after = robot;
    after.mp += drive.payload_change;
    return after;
  }

  /// ok() when valid, otherwise the first bad field, in the section of docs/simulation.md
  /// ("plant", "robot", "model", "friction", "akf", "lfdm", "controller", "sensors", "drive",
  /// "trajectory", "faults"; "" for duration, dt and substeps, the top-level keys).
  ConfigError validate() const noexcept {
    using detail::in_section;
    return detail::first_error(
        detail::check_positive_scalar("duration", duration),
        detail::check_positive_scalar("dt", dt),
        duration >= dt ? ConfigError{}
                       : detail::invalid("duration", double(duration), "at least one sample time dt"),
        record_every >= 1 ? ConfigError{}
                          : detail::invalid("record_every", double(record_every), "at least 1"),
        plant_error(),
        in_section(robot.validate(), "robot"),
        in_section(model ? model->validate() : ConfigError{}, "model"),
        in_section(friction.validate(), "friction"), control.validate(),
        in_section(sensors.validate(), "sensors"), in_section(drive.validate(), "drive"),
        in_section(payload_error(), "drive"),
        in_section(trajectory.validate(), "trajectory"), in_section(faults.validate(), "faults"));
  }

 private:
  /// PlantConfig::validate in the section "plant", but for `substeps`: a top-level key.
  ConfigError plant_error() const noexcept {
    const ConfigError e = plant.validate();
    return std::string_view(e.field) == "substeps" ? e : detail::in_section(e, "plant");
  }

  ConfigError payload_error() const noexcept {
    if (!drive.payload_changes() || robot_after_payload_change().validate().ok()) return {};
    return detail::invalid("payload_change", double(drive.payload_change),
                           "such that robot.mp + payload_change is positive");
  }
};

/// The record of a run of n = round(duration/dt) samples, t_k = k·dt, recorded every m =
/// record_every samples: every array row i holds sample k = i·m (see docs/simulation.md for what
/// each channel is), ceil(n/m) rows.
struct SimulationResult {
  using Channel = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  std::int64_t samples = 0;       ///< n, the samples the run took
  std::int64_t record_every = 1;  ///< m
  Eigen::VectorXd t;
  Channel theta, theta_d, dtheta, tau, zeta, zeta_hat_akf, zeta_hat_lfdm, zeta_hat_amb, lam, p, p_d;
  /// The baselines' estimates, n×3 for those the loop runs (ControlLoopConfig::runs), 0×3 for
  /// the others.
  Channel zeta_hat_momentum, zeta_hat_eso, zeta_hat_akf_model;
  IntegratorStats plant_stats;  ///< the plant's model evaluations and steps over the run
  /// The measured signals the estimators see: θ_m, θ̇_m and the accelerometer reading a_m
  /// (after the injected faults: NaN where a channel or sample is missing).
  Channel theta_m, dtheta_m, accel_m;
  /// Row k: the Health (as its integer) of each Estimator at sample k (kOff for a baseline that
  /// does not run).
  Eigen::Matrix<std::int8_t, Eigen::Dynamic, kEstimators, Eigen::RowMajor> health;
  /// How an estimator failed: at which sample (−1: it did not), with which status, and why.
  struct Failure {
    std::int64_t sample = -1;
    Status status = Status::kOk;
    std::string reason;  ///< to_string(status), with a hint where one applies
  };
  std::array<Failure, kEstimators> failures;  ///< by Estimator
  FaultCounts faults;                         ///< what the fault injector did
  /// Over every sample of the run: how many each Estimator had of each Health (by its integer).
  std::array<std::array<std::int64_t, 4>, kEstimators> health_counts{};

  /// Block statistics, filled when m > 1 (0 rows otherwise): row i covers the samples
  /// k ∈ [i·m, min((i+1)·m, n)) of recorded row i, so that the metrics of every sample (eq. 38,
  /// the tracking RMS, λ's minimum) are those of the full record over any window that starts on
  /// a recorded sample. Sums are taken in order over k, in double, of the recorded (double)
  /// values.
  Eigen::Matrix<double, Eigen::Dynamic, 3 * kEstimators, Eigen::RowMajor>
      block_sq_error;                ///< Σ (ζ − ζ̂)², columns 3·Estimator + joint (0 if it is off)
  Channel block_sq_tracking;         ///< Σ (θ_d − θ)²
  Channel block_lam_min;             ///< min λ
};

/// Runs the experiment. Throws std::invalid_argument for an invalid configuration or a
/// trajectory that leaves the workspace (checked at every sample before the run, naming the
/// first time and pose that fail), and std::runtime_error if the plant's model fails during the
/// run. An estimator that fails does not stop the run: the loop's fault policy goes on without
/// it and `failures` records when and why.
template <typename Scalar>
SimulationResult simulate(const SimulationConfig<Scalar>& config);

/// The same experiment on `plant` instead of the analytic plant of `config.plant` (whose
/// settings are then the external plant's to read): the sensors read the state, θ̈ and the
/// platform acceleration that `plant` reports. Throws as simulate(config) does, and lets
/// through what `plant` throws.
SimulationResult simulate(const SimulationConfig<double>& config, ExternalPlant& plant);

extern template SimulationResult simulate<double>(const SimulationConfig<double>&);
extern template SimulationResult simulate<float>(const SimulationConfig<float>&);

}  // namespace deltaest
