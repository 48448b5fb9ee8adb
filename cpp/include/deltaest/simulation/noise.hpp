// noise.hpp — the seeded noise source of the simulator: SplitMix64 uniforms and Box–Muller
// normals, specified bit for bit in docs/simulation.md so that the NumPy reference reproduces it.
#pragma once

#include <cmath>
#include <cstdint>

#include "deltaest/types.hpp"

namespace deltaest {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed = 0) noexcept : state_(seed) {}

  std::uint64_t next() noexcept {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in (0, 1].
  double uniform() noexcept { return double((next() >> 11) + 1) * 0x1.0p-53; }
  /// Standard normal, Box–Muller: r cos 2πu₂ first, then r sin 2πu₂ on the next call.
  double normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * kPi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * kPi * u2);
  }

 private:
  std::uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace deltaest
