// adaptive_gain.hpp — the adaptive tuning gain λ of paper eq. (35), which scales the estimated
// disturbance down while the tracking error is large.
#pragma once

#include <cmath>

#include "deltaest/config_error.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

template <typename Scalar>
struct AdaptiveGainConfig {
  Vec3<Scalar> e_m = Vec3<Scalar>::Constant(Scalar(1));    ///< error at which λ reaches k_t [rad]
  Vec3<Scalar> k_t = Vec3<Scalar>::Constant(Scalar(0.3));  ///< smallest gain, in (0, 1]

  /// ok() when valid, otherwise the first bad entry.
  ConfigError validate() const noexcept {
    return detail::first_error(
        detail::check_positive("e_m", e_m),
        detail::check_entries("k_t", k_t, [](Scalar v) { return v > 0 && v <= 1; }, "in (0, 1]"));
  }
};

/// λ_i = 1 − (1 − k_t,i)|e_i|/e_m,i held within [k_t,i, 1] (eq. 35). Real-time safe.
template <typename Scalar>
Vec3<Scalar> adaptive_gain(const AdaptiveGainConfig<Scalar>& config, const Vec3<Scalar>& e) noexcept {
  const auto k_t = config.k_t.array();
  const auto raw = Scalar(1) - (Scalar(1) - k_t) * e.array().abs() / config.e_m.array();
  return raw.max(k_t).min(Scalar(1)).matrix();
}

}  // namespace deltaest
