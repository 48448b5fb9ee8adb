// delay_line.hpp — a fixed-size delay of whole samples, shared by the sensor latency
// (sensors.hpp) and the actuation delay (drive.hpp).
#pragma once

#include <array>
#include <cstdint>

namespace deltaest {

/// The last MaxDelay + 1 values of a signal. push(x, d) returns the value pushed d pushes before
/// x, and the first value ever pushed while there is none that old (the signal held before it
/// started). Allocation-free; d must lie in [0, MaxDelay].
template <typename T, int MaxDelay>
class DelayLine {
 public:
  T push(const T& x, int delay) noexcept {
    constexpr int kSlots = MaxDelay + 1;
    if (pushed_ == 0) slots_.fill(x);
    const int head = int(pushed_ % kSlots);
    slots_[std::size_t(head)] = x;
    ++pushed_;
    return slots_[std::size_t((head - delay + kSlots) % kSlots)];
  }

 private:
  std::array<T, MaxDelay + 1> slots_{};
  std::int64_t pushed_ = 0;
};

}  // namespace deltaest
