// drive.hpp — the drive effects of docs/simulation.md ("Drive effects"): an actuation delay of
// whole samples and torque noise between the controller's command and the plant, and a payload
// change at a given time. All off by default; then the plant receives the command unchanged.
//
// Invariant: the configuration passed validation. deliver() draws three normals per sample from
// its own SplitMix64 stream when (and only when) the torque noise is on, so switching it on
// leaves the sensor noise of a run as it was.
#pragma once

#include <cmath>
#include <cstdint>

#include "deltaest/config_error.hpp"
#include "deltaest/simulation/delay_line.hpp"
#include "deltaest/simulation/noise.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// The longest actuation delay DriveConfig accepts [samples].
inline constexpr int kMaxDriveDelay = 64;

/// Drive effects between the controller and the plant, and a payload change.
template <typename Scalar>
struct DriveConfig {
  /// Samples between a torque command and the plant receiving it, 0 to kMaxDriveDelay.
  int delay = 0;
  Scalar torque_noise_var = Scalar(0);  ///< variance of the torque noise per joint [(N·m)²]
  Scalar payload_change = Scalar(0);    ///< Δm added to the payload m_p [kg] at payload_time
  Scalar payload_time = Scalar(0);      ///< when the payload changes [s]

  /// ok() when valid, otherwise the first bad field (the payload's own check, m_p + Δm > 0, is
  /// SimulationConfig's, which knows m_p).
  ConfigError validate() const noexcept {
    return detail::first_error(
        delay >= 0 && delay <= kMaxDriveDelay
            ? ConfigError{}
            : detail::invalid("delay", delay, "between 0 and 64 samples"),
        detail::is_non_negative(torque_noise_var)
            ? ConfigError{}
            : detail::invalid("torque_noise_var", double(torque_noise_var), detail::kNonNegative),
        std::isfinite(payload_change) ? ConfigError{}
                                      : detail::invalid("payload_change", double(payload_change),
                                                        "finite"),
        detail::is_non_negative(payload_time)
            ? ConfigError{}
            : detail::invalid("payload_time", double(payload_time), detail::kNonNegative));
  }

  /// Whether the payload changes during the run.
  bool payload_changes() const noexcept { return payload_change != Scalar(0); }
};

/// The torque the plant receives over [t_k, t_k+1] for the command τ_k: τ_{k−d} + σ n_k, with
/// τ_{k<0} = τ_0 (the drive holds the first command until the delayed ones arrive) and n_k
/// standard normal per joint from SplitMix64(seed ^ kDriveNoiseStream).
template <typename Scalar>
class Drive {
 public:
  using Config = DriveConfig<Scalar>;
  using V3 = Vec3<Scalar>;
  /// Mixed into the run's seed for the torque noise: a stream of its own.
  static constexpr std::uint64_t kDriveNoiseStream = 0xd1b54a32d192ed03ULL;

  /// A drive of `config` (validated by the caller) with its noise from the run's `seed`.
  Drive(const Config& config, std::uint64_t seed) noexcept
      : config_(config),
        sigma_(std::sqrt(config.torque_noise_var)),
        rng_(seed ^ kDriveNoiseStream) {}

  /// The torque delivered for the command `tau` of this sample. Real-time safe.
  V3 deliver(const V3& tau) noexcept {
    if (config_.delay == 0 && config_.torque_noise_var == 0) return tau;  // the ideal drive
    V3 out = delay_.push(tau, config_.delay);
    if (config_.torque_noise_var > 0) {
      for (int i = 0; i < kJoints; ++i) out(i) += sigma_ * Scalar(rng_.normal());
    }
    return out;
  }

 private:
  Config config_;
  Scalar sigma_;
  SplitMix64 rng_;
  DelayLine<V3, kMaxDriveDelay> delay_;
};

// Instantiated once, in cpp/src/simulation.cpp (the deltaest::sim library).
extern template class Drive<double>;
extern template class Drive<float>;

}  // namespace deltaest
