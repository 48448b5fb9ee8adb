// fuzz_input.hpp — what every libFuzzer harness of tests/fuzz shares: a decoder that turns the
// fuzzer's bytes into numbers that include the values which break numerical code (NaN, ±inf,
// ±0, the largest and smallest normal numbers, subnormals, raw bit patterns), and the checks of
// the per-sample contract of docs/realtime.md.
//
// The contract checked by every harness, per call: no crash and no sanitizer report (the build
// adds AddressSanitizer and UndefinedBehaviorSanitizer); a call that returns Status::kOk gives
// finite outputs; a call that returns any other status leaves its outputs and the object's
// bytes exactly as they were (memcmp against a copy taken before the call).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>

#include "deltaest/deltaest.hpp"

namespace deltaest::fuzz {

[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", file, line, what);
  std::abort();
}

/// Aborts (a crash that libFuzzer records with the input) when `cond` is false.
#define FUZZ_CHECK(cond) \
  ((cond) ? static_cast<void>(0) : ::deltaest::fuzz::fail(#cond, __FILE__, __LINE__))

/// Reads the fuzzer's bytes front to back; past the end every byte reads as zero.
class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) noexcept : data_(data), size_(size) {}

  bool exhausted() const noexcept { return pos_ >= size_; }
  std::uint8_t byte() noexcept { return exhausted() ? 0 : data_[pos_++]; }
  bool flag() noexcept { return (byte() & 1u) != 0; }

  /// One number. A selector byte chooses among: 16 special values (1 in 8), the raw bits of the
  /// next sizeof(Scalar) bytes (1 in 16), or — the rest — a value typical of the argument,
  /// centre + half_width·s with s in [−1, 1] from the next two bytes, so that most inputs reach
  /// the code past the input checks.
  template <typename Scalar>
  Scalar number(double centre, double half_width) noexcept {
    const std::uint8_t selector = byte();
    if (selector < 32) return special<Scalar>(selector % 16);
    if (selector < 48) {
      using Bits = std::conditional_t<sizeof(Scalar) == 8, std::uint64_t, std::uint32_t>;
      Bits bits = 0;
      for (std::size_t i = 0; i < sizeof(Scalar); ++i) bits = (bits << 8) | byte();
      Scalar out;
      std::memcpy(&out, &bits, sizeof(out));
      return out;
    }
    const int raw = int(byte()) << 8 | int(byte());  // 0 … 65535
    const double s = (raw - 32767.5) / 32767.5;
    return Scalar(centre + half_width * s);
  }

  template <typename Scalar, int N>
  Eigen::Matrix<Scalar, N, 1> vector(double centre, double half_width) noexcept {
    Eigen::Matrix<Scalar, N, 1> out;
    for (int i = 0; i < N; ++i) out(i) = number<Scalar>(centre, half_width);
    return out;
  }

  template <typename Scalar>
  Vec3<Scalar> vec3(double centre, double half_width) noexcept {
    return vector<Scalar, kJoints>(centre, half_width);
  }

  /// A robot model: the Table 2 robot, or (one input in two) one with its geometry perturbed by
  /// up to ±30 %, kept only if it passes validation.
  template <typename Scalar>
  DeltaParams<Scalar> robot_params() noexcept {
    DeltaParams<Scalar> p;
    if (!flag()) return p;
    DeltaParams<Scalar> q = p;
    q.f = number<Scalar>(double(p.f), 0.3 * double(p.f));
    q.r = number<Scalar>(double(p.r), 0.3 * double(p.r));
    q.la = number<Scalar>(double(p.la), 0.3 * double(p.la));
    q.lb = number<Scalar>(double(p.lb), 0.3 * double(p.lb));
    return valid(q) ? q : p;
  }

 private:
  template <typename Scalar>
  static Scalar special(int k) noexcept {
    using L = std::numeric_limits<Scalar>;
    const Scalar table[16] = {L::quiet_NaN(), -L::quiet_NaN(),  L::infinity(),    -L::infinity(),
                              Scalar(0),      -Scalar(0),       L::max(),         L::lowest(),
                              L::min(),       -L::min(),        L::denorm_min(),  -L::denorm_min(),
                              Scalar(1e30),   Scalar(-1e30),    L::epsilon(),     Scalar(1)};
    return table[k];
  }

  template <typename Scalar>
  static bool valid(const DeltaParams<Scalar>& p) noexcept {
    try {
      return p.validate().empty();
    } catch (...) {  // validate() builds a message and may allocate
      return false;
    }
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// The bytes of an object, to prove that a failed call changed nothing.
template <typename T>
class Snapshot {
 public:
  explicit Snapshot(const T& object) noexcept { std::memcpy(bytes_, &object, sizeof(T)); }
  bool unchanged(const T& object) const noexcept {
    return std::memcmp(bytes_, &object, sizeof(T)) == 0;
  }

 private:
  alignas(T) unsigned char bytes_[sizeof(T)];
};

/// A status the library defines.
inline bool known(Status s) noexcept {
  return int(s) >= int(Status::kOk) && int(s) <= int(Status::kNumericalFailure);
}

}  // namespace deltaest::fuzz

/// Defines libFuzzer's entry point: the first byte chooses the scalar type, then
/// `harness<Scalar>(input)` (a function template of the harness file) runs on the rest.
#define DELTAEST_FUZZ_HARNESS(harness)                                                     \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {     \
    ::deltaest::fuzz::Input in(data, size);                                                \
    if (in.flag()) {                                                                       \
      harness<double>(in);                                                                 \
    } else {                                                                               \
      harness<float>(in);                                                                  \
    }                                                                                      \
    return 0;                                                                              \
  }
