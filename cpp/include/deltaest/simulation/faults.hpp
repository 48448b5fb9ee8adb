// faults.hpp — the sensor, bus and drive faults the simulator can inject (docs/simulation.md,
// "Faults"): whole samples missing, single channels NaN, accelerometer samples missing, an
// encoder whose reading freezes, and drive saturation. The controller's answer to them is
// ControlLoop's fault policy (docs/realtime.md, "Faults"); this header belongs to the simulator.
//
// Invariant: the configuration passed validate(). The random draws come from a SplitMix64
// stream of their own, seeded from the scenario seed by a fixed constant (kFaultSeedOffset), and
// every sample draws the same number of uniforms whatever the probabilities: turning faults on
// changes neither the sensor noise nor, with the same seed, which samples the other kinds of
// fault hit. With every fault off the injector changes nothing, bit for bit.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "deltaest/config_error.hpp"
#include "deltaest/control/control_loop.hpp"
#include "deltaest/simulation/noise.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// The fault stream's seed is the scenario seed plus this constant (mod 2⁶⁴).
inline constexpr std::uint64_t kFaultSeedOffset = 0xFA0175EEDull;

/// Uniforms drawn per sample, in this order: one for the dropout, one per measured channel
/// (θ₁..₃, θ̇₁..₃, a₁..₃) for NaN, one for the accelerometer dropout.
inline constexpr int kFaultDrawsPerSample = 2 + 3 * kJoints;

/// A joint whose encoder reading freezes over [start, stop): θ_m of that joint keeps the value
/// it had at the last sample before `start`. joint = −1: none.
template <typename Scalar>
struct StuckEncoder {
  int joint = -1;              ///< 0, 1 or 2; −1 = no stuck encoder
  Scalar start = Scalar(0);    ///< first time of the fault [s]
  Scalar stop = Scalar(0);     ///< the reading follows the joint again from this time on [s]
};

/// The faults of one run. All off by default.
template <typename Scalar>
struct FaultConfig {
  Scalar dropout_prob = Scalar(0);        ///< P(a whole sample is missing)
  Scalar nan_prob = Scalar(0);            ///< P(one measured channel reads NaN), per channel
  Scalar accel_dropout_prob = Scalar(0);  ///< P(the accelerometer sample is missing)
  StuckEncoder<Scalar> stuck_encoder;
  /// Drive saturation: the plant receives τ_j clipped to ±torque_limit_j [N·m]; 0 or +inf = none.
  Vec3<Scalar> torque_limit = Vec3<Scalar>::Zero();

  /// ok() when valid, otherwise the first bad field.
  ConfigError validate() const noexcept {
    constexpr const char* kProbability = "a probability in [0, 1]";
    const auto probability = [&](const char* name, Scalar p) {
      return p >= Scalar(0) && p <= Scalar(1) ? ConfigError{}
                                               : detail::invalid(name, double(p), kProbability);
    };
    const StuckEncoder<Scalar>& s = stuck_encoder;
    const bool on = s.joint >= 0;
    return detail::first_error(
        probability("dropout_prob", dropout_prob), probability("nan_prob", nan_prob),
        probability("accel_dropout_prob", accel_dropout_prob),
        s.joint >= -1 && s.joint < kJoints
            ? ConfigError{}
            : detail::invalid("stuck_encoder", s.joint, "a joint 0, 1, 2, or -1 for none", 0),
        !on || detail::is_non_negative(s.start)
            ? ConfigError{}
            : detail::invalid("stuck_encoder", double(s.start), detail::kNonNegative, 1),
        !on || (std::isfinite(s.stop) && s.stop >= s.start)
            ? ConfigError{}
            : detail::invalid("stuck_encoder", double(s.stop), "finite and at least the start", 2),
        detail::check_torque_limit(torque_limit));
  }

  /// True when some fault is on.
  bool any() const noexcept {
    return dropout_prob > Scalar(0) || nan_prob > Scalar(0) || accel_dropout_prob > Scalar(0) ||
           stuck_encoder.joint >= 0 || (torque_limit.array() > Scalar(0)).any();
  }
};

/// What the injector did over a run (docs/simulation.md, "Faults").
struct FaultCounts {
  std::int64_t dropped = 0;       ///< whole samples missing
  std::int64_t nan_channels = 0;  ///< channels set to NaN (in samples that were not dropped)
  std::int64_t accel_dropped = 0; ///< accelerometer samples missing (in samples not dropped)
  std::int64_t stuck = 0;         ///< samples with the stuck encoder frozen
  std::int64_t saturated = 0;     ///< samples where the drive clipped at least one joint
};

/// Applies a FaultConfig to the measurements of each sample and to the torque the plant gets.
template <typename Scalar>
class FaultInjector {
 public:
  using V3 = Vec3<Scalar>;

  FaultInjector(const FaultConfig<Scalar>& config, std::uint64_t seed) noexcept
      : config_(config), rng_(seed + kFaultSeedOffset) {}

  /// Sample `t` [s]: the stuck encoder first (on the sensor's reading), then the dropout
  /// (valid = false and every channel NaN), the NaN channels and the accelerometer dropout
  /// (a = NaN). Draws kFaultDrawsPerSample uniforms u ∈ (0, 1]; a fault of probability p hits
  /// when u < p, so p = 0 never and p = 1 always. The stuck reading is the sensor's reading of
  /// the last sample before `start` (of the first sample when none precedes it).
  /// Real-time safe: no allocation, no exceptions, bounded time.
  void apply(Scalar t, ControlInput<Scalar>& in) noexcept {
    constexpr Scalar kNan = std::numeric_limits<Scalar>::quiet_NaN();
    const StuckEncoder<Scalar>& s = config_.stuck_encoder;
    if (s.joint >= 0) {
      if (t < s.start || !has_frozen_) {
        frozen_ = in.theta(s.joint);
        has_frozen_ = true;
      }
      if (t >= s.start && t < s.stop) {
        in.theta(s.joint) = frozen_;
        ++counts_.stuck;
      }
    }
    double u[kFaultDrawsPerSample];
    for (double& x : u) x = rng_.uniform();
    if (u[0] < double(config_.dropout_prob)) {
      in.valid = false;
      in.theta.setConstant(kNan);
      in.dtheta.setConstant(kNan);
      in.accel.setConstant(kNan);
      ++counts_.dropped;
      return;
    }
    for (int i = 0; i < 3 * kJoints; ++i) {
      if (u[1 + i] < double(config_.nan_prob)) {
        channel(in, i) = kNan;
        ++counts_.nan_channels;
      }
    }
    if (u[1 + 3 * kJoints] < double(config_.accel_dropout_prob)) {
      in.accel.setConstant(kNan);
      ++counts_.accel_dropped;
    }
  }

  /// The torque the drives deliver for the command `tau` [N·m]: clipped to ±torque_limit where
  /// a limit is set. Real-time safe: no allocation, no exceptions, bounded time.
  V3 saturate(const V3& tau) noexcept {
    V3 out = tau;
    counts_.saturated += detail::clip_torque(out, config_.torque_limit);
    return out;
  }

  const FaultCounts& counts() const noexcept { return counts_; }
  const FaultConfig<Scalar>& config() const noexcept { return config_; }

 private:
  static Scalar& channel(ControlInput<Scalar>& in, int i) noexcept {
    return i < kJoints ? in.theta(i) : i < 2 * kJoints ? in.dtheta(i - kJoints)
                                                       : in.accel(i - 2 * kJoints);
  }

  FaultConfig<Scalar> config_;
  SplitMix64 rng_;
  Scalar frozen_ = Scalar(0);
  bool has_frozen_ = false;
  FaultCounts counts_;
};

// Instantiated once, in cpp/src/simulation.cpp (the deltaest::sim library).
extern template class FaultInjector<double>;
extern template class FaultInjector<float>;

}  // namespace deltaest
