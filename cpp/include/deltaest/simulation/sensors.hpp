// sensors.hpp — the simulated sensors of paper §6 (docs/simulation.md): encoder angles,
// the backward-difference velocity with noise, and the platform accelerometer with bias and
// noise, all read from the true state of the simulated robot.
//
// Invariant: the configuration passed validation. read() draws exactly six normals per sample
// (three for the velocity, then three for the accelerometer) from its own SplitMix64, so a run is
// reproducible from the seed alone and the NumPy reference draws the same numbers.
#pragma once

#include <cmath>
#include <cstdint>

#include "deltaest/config_error.hpp"
#include "deltaest/control/control_loop.hpp"
#include "deltaest/format.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/simulation/delay_line.hpp"
#include "deltaest/simulation/noise.hpp"

namespace deltaest {

/// The platform acceleration a = J θ̈ + J̇ θ̇ of eq. (32) [m/s²] from the kinematics `kin` at
/// (θ, θ̇).
template <typename Scalar>
Vec3<Scalar> platform_acceleration(const KinematicsData<Scalar>& kin, const Vec3<Scalar>& ddtheta,
                                   const Vec3<Scalar>& dtheta) noexcept {
  return kin.J * ddtheta + kin.Jdot * dtheta;
}

/// The longest accelerometer latency SensorConfig accepts [samples].
inline constexpr int kMaxSensorLatency = 64;

/// Sensor models of paper §6: encoder, backward-difference velocity, platform accelerometer.
template <typename Scalar>
struct SensorConfig {
  Scalar velocity_noise_var = Scalar(0.001);  ///< variance of the θ̇ pseudo-measurement noise
  Scalar accel_noise_var = Scalar(0.001);     ///< variance of the accelerometer noise per axis
  int encoder_counts = 0;                     ///< counts per revolution; 0 = exact angles
  Vec3<Scalar> accel_bias = Vec3<Scalar>::Zero();  ///< constant accelerometer bias [m/s²]
  /// Bandwidth of the accelerometer: a first-order low-pass of cut-off f_c [Hz] on the
  /// acceleration; 0 = ideal (no filter).
  Scalar accel_cutoff_hz = Scalar(0);
  /// Samples between the acceleration and its reading (bus and processing), 0 to
  /// kMaxSensorLatency.
  int accel_latency = 0;

  /// ok() when valid, otherwise the first bad field.
  ConfigError validate() const noexcept {
    const auto non_negative = [](const char* name, Scalar v) {
      return detail::is_non_negative(v) ? ConfigError{}
                                        : detail::invalid(name, double(v), detail::kNonNegative);
    };
    return detail::first_error(
        non_negative("velocity_noise_var", velocity_noise_var),
        non_negative("accel_noise_var", accel_noise_var),
        encoder_counts >= 0 ? ConfigError{}
                            : detail::invalid("encoder_counts", encoder_counts, "non-negative"),
        detail::check_finite("accel_bias", accel_bias),
        non_negative("accel_cutoff_hz", accel_cutoff_hz),
        accel_latency >= 0 && accel_latency <= kMaxSensorLatency
            ? ConfigError{}
            : detail::invalid("accel_latency", accel_latency, "between 0 and 64 samples"));
  }
};

/// What the controller reads at t_k: θ_m = encoder(θ), θ̇_m = (θ_m,k − θ_m,k−1)/T + σ_v n_v and
/// a_m,k = y_{k−d} + bias + σ_a n_a, with n_v, n_a standard normal per joint/axis, d the latency
/// and y the platform acceleration a = J θ̈ + J̇ θ̇ (eq. 32) through the accelerometer's
/// bandwidth: y_k = y_{k−1} + α (a_k − y_{k−1}), α = 1 − exp(−2π f_c T) (the exact discrete
/// first-order low-pass for an input held over the sample), y_0 = a_0 and y_{k<0} = y_0 (the
/// robot at rest before the run). With f_c = 0 and d = 0, a_m = a + bias + σ_a n_a.
template <typename Scalar>
class Sensors {
 public:
  using Config = SensorConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// Sensors sampled every `dt` [s] with noise drawn from SplitMix64(`seed`), the backward
  /// difference starting at the angles `theta0` (the robot at rest). Throws ConfigException when
  /// `config` fails validation, std::invalid_argument when dt is not finite and positive.
  Sensors(const Config& config, Scalar dt, std::uint64_t seed, const V3& theta0)
      : config_(config),
        dt_(dt),
        sigma_v_(std::sqrt(config.velocity_noise_var)),
        sigma_a_(std::sqrt(config.accel_noise_var)),
        rng_(seed) {
    detail::require(config.validate());
    detail::require(detail::check_positive_scalar("dt", dt));
    theta_m_prev_ = encoder(theta0, config.encoder_counts);
    if (config.accel_cutoff_hz > 0) {
      alpha_ = Scalar(-std::expm1(-2 * kPi * double(config.accel_cutoff_hz) * double(dt)));
    }
  }

  /// One reading from the true state: angles `theta` [rad], velocities `dtheta` [rad/s], the
  /// acceleration `ddtheta` [rad/s²] and the kinematics `kin` (J, J̇) at that state. Writes the
  /// measurement fields theta, dtheta and accel of `in` (the others are the caller's).
  /// Real-time safe: no allocation, no exceptions, bounded time.
  void read(const V3& theta, const V3& dtheta, const V3& ddtheta,
            const KinematicsData<Scalar>& kin, ControlInput<Scalar>& in) noexcept {
    read(theta, platform_acceleration(kin, ddtheta, dtheta), in);
  }

  /// The same reading from the angles and the platform acceleration `accel` [m/s²] itself (a
  /// plant that is not the analytic model, simulation/external_plant.hpp, knows it without J
  /// and J̇; the velocity is measured from the angles alone). Real-time safe: no allocation, no
  /// exceptions, bounded time.
  void read(const V3& theta, const V3& accel, ControlInput<Scalar>& in) noexcept {
    V3 nv, na;
    for (int i = 0; i < kJoints; ++i) nv(i) = Scalar(rng_.normal());
    for (int i = 0; i < kJoints; ++i) na(i) = Scalar(rng_.normal());
    in.theta = encoder(theta, config_.encoder_counts);
    in.dtheta = (in.theta - theta_m_prev_) / dt_ + sigma_v_ * nv;
    theta_m_prev_ = in.theta;
    if (config_.accel_cutoff_hz == 0 && config_.accel_latency == 0) {  // the ideal sensor
      in.accel = accel + config_.accel_bias + sigma_a_ * na;
      return;
    }
    const V3& a = accel;
    if (started_ && config_.accel_cutoff_hz > 0) {
      filtered_ += alpha_ * (a - filtered_);
    } else {
      filtered_ = a;
    }
    started_ = true;
    in.accel = latency_.push(filtered_, config_.accel_latency) + config_.accel_bias + sigma_a_ * na;
  }

  /// θ rounded to the nearest of `counts` steps per revolution (half away from zero); θ itself
  /// when counts = 0.
  static V3 encoder(const V3& theta, int counts) noexcept {
    if (counts == 0) return theta;
    const Scalar q = Scalar(2 * kPi) / Scalar(counts);
    return (q * (theta / q).array().round()).matrix();
  }

  const Config& config() const noexcept { return config_; }
  Scalar dt() const noexcept { return dt_; }

 private:
  Config config_;
  Scalar dt_;
  Scalar sigma_v_, sigma_a_;
  SplitMix64 rng_;
  V3 theta_m_prev_ = V3::Zero();
  Scalar alpha_ = Scalar(1);                      ///< the low-pass's α (1: no filter)
  V3 filtered_ = V3::Zero();  ///< y_k, the band-limited acceleration
  bool started_ = false;      ///< y has its first value
  DelayLine<V3, kMaxSensorLatency> latency_;
};

// Instantiated once, in cpp/src/simulation.cpp (the deltaest::sim library).
extern template class Sensors<double>;
extern template class Sensors<float>;

}  // namespace deltaest
