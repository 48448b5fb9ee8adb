// fuzz_input.hpp — what every libFuzzer harness of tests/fuzz shares: a decoder that turns the
// fuzzer's bytes into numbers that include the values which break numerical code (NaN, ±inf,
// ±0, the largest and smallest normal numbers, subnormals, raw bit patterns) and into
// configurations, and the checks of the per-sample contract of docs/realtime.md.
//
// The contract checked by every harness, per call (checked()): no crash and no sanitizer report
// (the build adds AddressSanitizer and UndefinedBehaviorSanitizer); the status is one a
// per-sample function may return; a call that returns Status::kOk leaves finite results (and,
// for the AKFs, P exactly symmetric and positive semi-definite up to rounding, with adaptation
// too: the safeguard of Akf::step keeps R(k) positive definite, and in float the Joseph form
// of the correction keeps P so); a call that
// returns any other status leaves the object and its output arguments exactly as they were
// (memcmp against a copy of their bytes taken before the call); and kNonFiniteInput is returned
// exactly when an input holds NaN or ±inf. Configurations are built through the noexcept
// configure() calls, with fuzzed values: kOk exactly when validate() accepts them, and a refused
// one leaves the object as it was (configured()).
#pragma once

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <tuple>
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
      for (std::size_t i = 0; i < sizeof(Scalar); ++i) bits = Bits(bits << 8) | byte();
      Scalar out;
      std::memcpy(&out, &bits, sizeof(out));
      return out;
    }
    const int high = byte();
    const int raw = high << 8 | int(byte());  // 0 … 65535
    const double s = (raw - 32767.5) / 32767.5;
    return Scalar(centre + half_width * s);
  }

  /// 10^e with e = number(centre, half_width): a tuning value over many decades (and, through
  /// the special values of e, 0, +inf and NaN).
  template <typename Scalar>
  Scalar decades(double centre, double half_width) noexcept {
    return Scalar(std::pow(10.0, double(number<Scalar>(centre, half_width))));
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

  /// The default `Config` or, one input in two, the default changed by `fuzz(config)`.
  template <typename Config, typename Fuzz>
  Config either_default(Fuzz&& fuzz) noexcept {
    Config c;
    if (flag()) fuzz(c);
    return c;
  }

  /// Robot parameters: Table 2, or its geometry perturbed by up to ±30 % (which may fail
  /// validation).
  template <typename Scalar>
  DeltaParams<Scalar> robot_params() noexcept {
    return either_default<DeltaParams<Scalar>>([this](DeltaParams<Scalar>& p) {
      p.f = number<Scalar>(double(p.f), 0.3 * double(p.f));
      p.r = number<Scalar>(double(p.r), 0.3 * double(p.r));
      p.la = number<Scalar>(double(p.la), 0.3 * double(p.la));
      p.lb = number<Scalar>(double(p.lb), 0.3 * double(p.lb));
    });
  }

  /// The sample time T: 1 ms, or (one input in two) 10^(−3 ± 3) s or a special value.
  template <typename Scalar>
  Scalar dt() noexcept {
    return flag() ? decades<Scalar>(-3.0, 3.0) : Scalar(kPaperSampleTime);
  }

  /// The nominal inertia Ī: the Table 2 robot's, or (one input in two) 10^(−2 ± 3) kg·m².
  template <typename Scalar>
  Scalar inertia() noexcept {
    return flag() ? decades<Scalar>(-2.0, 3.0) : DeltaRobot<Scalar>().nominal_inertia();
  }

  /// AKF tuning: Table 4, or N_R, N_Q, R(0), Q(0), P(0) over decades and x̂(0), ē(0), ω̄(0)
  /// fuzzed (which may fail validation).
  template <typename Scalar>
  AkfConfig<Scalar> akf_config() noexcept {
    return either_default<AkfConfig<Scalar>>([this](AkfConfig<Scalar>& c) {
      c.adaptive = flag();
      c.n_r = decades<Scalar>(3.0, 3.5);
      c.n_q = decades<Scalar>(3.0, 3.5);
      c.r0.setConstant(decades<Scalar>(-1.0, 4.0));
      c.q0.setConstant(decades<Scalar>(-3.0, 4.0));
      c.p0.setConstant(decades<Scalar>(2.0, 4.0));
      c.r0(byte() % kMeasurements) = decades<Scalar>(-1.0, 4.0);
      c.q0(byte() % kStates) = decades<Scalar>(-3.0, 4.0);
      c.x0 = vector<Scalar, kStates>(0.0, 1.0);
      c.e_bar0(byte() % kMeasurements) = number<Scalar>(0.0, 1.0);
      c.omega_bar0(byte() % kStates) = number<Scalar>(0.0, 1.0);
    });
  }

  /// Momentum observer gains: K_O = 100 1/s, or K_O per joint over decades.
  template <typename Scalar>
  MomentumObserverConfig<Scalar> momentum_config() noexcept {
    using Config = MomentumObserverConfig<Scalar>;
    return either_default<Config>([this](Config& c) {
      for (int i = 0; i < kJoints; ++i) c.gain(i) = decades<Scalar>(2.0, 3.0);
    });
  }

  /// ESO bandwidths: ω_o = 200 rad/s, or ω_o per joint over decades.
  template <typename Scalar>
  EsoConfig<Scalar> eso_config() noexcept {
    return either_default<EsoConfig<Scalar>>([this](EsoConfig<Scalar>& c) {
      for (int i = 0; i < kJoints; ++i) c.bandwidth(i) = decades<Scalar>(2.0, 3.0);
    });
  }

  /// Friction coefficients of eq. 36: Table 3, or each coefficient over decades (0, +inf and
  /// NaN included through the special values, which may fail validation).
  template <typename Scalar>
  FrictionParams<Scalar> friction_params() noexcept {
    return either_default<FrictionParams<Scalar>>([this](FrictionParams<Scalar>& p) {
      for (Vec3<Scalar>* g : {&p.gamma1, &p.gamma2, &p.gamma3, &p.gamma4, &p.gamma5, &p.gamma6}) {
        for (int i = 0; i < kJoints; ++i) (*g)(i) = decades<Scalar>(0.0, 3.0);
      }
    });
  }

  /// LFDM tuning: σ = 5, or σ per joint over decades.
  template <typename Scalar>
  LfdmConfig<Scalar> lfdm_config() noexcept {
    return either_default<LfdmConfig<Scalar>>([this](LfdmConfig<Scalar>& c) {
      for (int i = 0; i < kJoints; ++i) c.sigma(i) = decades<Scalar>(1.0, 3.0);
    });
  }

  /// PD gains: Section 6.1, or k_p, k_d, N fuzzed.
  template <typename Scalar>
  PdConfig<Scalar> pd_config() noexcept {
    return either_default<PdConfig<Scalar>>([this](PdConfig<Scalar>& c) {
      c.kp = vec3<Scalar>(100.0, 100.0);
      c.kd = vec3<Scalar>(10.0, 10.0);
      c.n = decades<Scalar>(2.0, 3.0);
    });
  }

  /// The adaptive gain of eq. 35: the defaults, or e_m and k_t fuzzed.
  template <typename Scalar>
  AdaptiveGainConfig<Scalar> gain_config() noexcept {
    return either_default<AdaptiveGainConfig<Scalar>>([this](AdaptiveGainConfig<Scalar>& c) {
      c.e_m = vec3<Scalar>(1.0, 1.0);
      c.k_t = vec3<Scalar>(0.5, 0.5);
    });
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

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// The bytes of one or more objects, to prove that a failed call changed nothing.
template <typename... T>
class Snapshot {
 public:
  explicit Snapshot(const T&... objects) noexcept {
    std::size_t at = 0;
    ((std::memcpy(bytes_ + at, &objects, sizeof(T)), at += sizeof(T)), ...);
  }
  bool unchanged(const T&... objects) const noexcept {
    std::size_t at = 0;
    bool same = true;
    ((same = same && std::memcmp(bytes_ + at, &objects, sizeof(T)) == 0, at += sizeof(T)), ...);
    return same;
  }

 private:
  unsigned char bytes_[(sizeof(T) + ...)];
};

/// A status a per-sample function may return (kInvalidConfig is configure()'s alone).
inline bool known(Status s) noexcept {
  return int(s) >= int(Status::kOk) && int(s) <= int(Status::kInvalidInput) &&
         s != Status::kInvalidConfig;
}

/// One call of a per-sample function under the contract: `call()` makes the call and returns its
/// status, `ok()` tells whether the results of a kOk call are as they must be (finite, ...), and
/// `state...` is everything the call may change (the object, the output arguments): for any
/// other status it must be bit-identical afterwards. `inputs_finite`: whether every input is
/// finite, which is exactly when kNonFiniteInput must not come back.
template <typename Call, typename Ok, typename... State>
Status checked(bool inputs_finite, Call&& call, Ok&& ok, const State&... state) {
  const Snapshot<State...> before(state...);
  const Status s = call();
  FUZZ_CHECK(known(s));
  if (s == Status::kOk) {
    FUZZ_CHECK(ok());
  } else {
    FUZZ_CHECK(before.unchanged(state...));
  }
  FUZZ_CHECK((s == Status::kNonFiniteInput) == !inputs_finite);
  return s;
}

/// A configure() call (`configure()` makes it) on `object`: kOk exactly when `valid` (what the
/// matching validate() said), and a refused configuration leaves the object bit-identical.
template <typename Object, typename Configure>
void configured(const Object& object, bool valid, Configure&& configure) {
  const Snapshot<Object> before(object);
  const Status s = configure();
  FUZZ_CHECK(s == (valid ? Status::kOk : Status::kInvalidConfig));
  if (s != Status::kOk) FUZZ_CHECK(before.unchanged(object));
}

/// An `Object` (an estimator or the controller) built by configure(args...) on the fuzzed
/// `args`, checked by configured(). A tuple, so that its braced initialisation reads the input
/// in order.
template <typename Object, typename... Args>
Object configured_from(const std::tuple<Args...>& args) {
  Object out;
  std::apply(
      [&out](const Args&... a) {
        configured(out, Object::validate(a...).ok(), [&] { return out.configure(a...); });
      },
      args);
  return out;
}

/// A robot from robot_params(), through DeltaRobot::configure (the Table 2 robot when refused).
template <typename Scalar>
DeltaRobot<Scalar> robot(Input& in) {
  DeltaRobot<Scalar> out;
  const DeltaParams<Scalar> p = in.robot_params<Scalar>();
  configured(out, p.validate().ok(), [&] { return out.configure(p); });
  return out;
}

/// A_d of eq. 8 for the filter `f`, in double.
template <typename Filter>
Eigen::Matrix<double, kStates, kStates> transition(const Filter& f) {
  Eigen::Matrix<double, kStates, kStates> a = Eigen::Matrix<double, kStates, kStates>::Identity();
  a.template block<kJoints, kJoints>(0, kJoints).diagonal().setConstant(double(f.dt()));
  a.template block<kJoints, kJoints>(kJoints, 2 * kJoints)
      .diagonal()
      .setConstant(-double(f.dt()) / double(f.inertia()));
  return a;
}

/// The scale of the rounding in one AKF call from the state of `f`: ‖ |A_d| |P| |A_d|ᵀ + Q ‖
/// (Frobenius), in double. The computed prediction A_d P A_dᵀ + Q carries errors of order ε times
/// this (the bound of a product of matrices), and the correction P⁻ − Wᵀ W, with Wᵀ W ≤ P⁻,
/// errors of order ε‖P⁻‖, which this bounds too.
template <typename Filter>
double rounding_scale(const Filter& f) {
  using M = Eigen::Matrix<double, kStates, kStates>;
  const M a = transition(f).cwiseAbs();
  const M prior =
      a * f.P().template cast<double>().cwiseAbs() * a.transpose();
  return (prior + f.q_diag().template cast<double>().asDiagonal().toDenseMatrix()).norm();
}

/// P symmetric bit for bit and its smallest eigenvalue ≥ −64·9·ε·max(largest |eigenvalue|,
/// `scale`), ε of Scalar: positive semi-definite up to the rounding of a call whose rounding
/// scale (rounding_scale() of the state before it) is `scale`. Prints the eigenvalues when not.
/// The eigenvalues of the symmetric `P` (its lower triangle) into `values`; false when the
/// solver does not converge. Compiled once, in fuzz_support.cpp, for every harness: the
/// eigensolver is the costliest template of the harnesses to compile.
bool eigenvalues(const Eigen::Matrix<double, kStates, kStates>& P,
                 Eigen::Matrix<double, kStates, 1>& values);

template <typename Scalar>
bool symmetric_psd(const StateMat<Scalar>& P, double scale) {
  if (!(P == P.transpose())) return false;
  // Eigenvalues in double whatever Scalar is: the check must not add rounding of its own.
  Eigen::Matrix<double, kStates, 1> values;
  if (!eigenvalues(P.template cast<double>(), values)) return false;
  const double largest = values.cwiseAbs().maxCoeff();
  const double tol = 64.0 * kStates * double(std::numeric_limits<Scalar>::epsilon()) *
                     std::max(largest, scale);
  if (values.minCoeff() >= -tol) return true;
  std::fprintf(stderr, "P: smallest eigenvalue %.17g, largest |eigenvalue| %.17g, scale %.17g\n",
               values.minCoeff(), largest, scale);
  return false;
}

/// The state of an Akf or AkfDecoupled after a kOk call: x̂, P, diag Q, diag R, ē, ω̄ finite,
/// diag Q and diag R non-negative (eqs. 23, 25), P exactly symmetric and positive
/// semi-definite up to the rounding of a call of rounding scale `scale` or trace R(k), the larger
/// (symmetric_psd), with
/// or without adaptation: where eq. 14 makes R(k) indefinite (the fuzzer found that at once,
/// e.g. T = 1 s, Ī = 0.01, P(0) = 10⁶, R(0) = 10³, N_R = 10^6.5: variances of −2163 after the
/// paper's correction), the safeguard of Akf::step replaces it (docs/estimators.md, Numerics).
/// True, or a failed check naming what is wrong.
template <typename Filter>
bool akf_state_ok(const Filter& f, double scale) {
  FUZZ_CHECK(f.x().allFinite() && f.P().allFinite());
  FUZZ_CHECK(f.q_diag().allFinite() && f.r_diag().allFinite());
  FUZZ_CHECK(f.e_bar().allFinite() && f.omega_bar().allFinite());
  FUZZ_CHECK((f.q_diag().array() >= 0).all() && (f.r_diag().array() >= 0).all());
  FUZZ_CHECK(f.P() == f.P().transpose());
  // The R(k) of the correction carries the rounding of its own entries, of order ε‖R(k)‖
  // (ε‖d‖²/(N_R − 1) for a large innovation d, in the biased estimate too), which P inherits:
  // its trace, diag R(k) summed after the call, joins the scale. In float, where
  // P⁻ − Wᵀ W went indefinite beyond this bound (docs/realtime.md, "Found so far" (3)), the
  // Joseph form of the correction (detail::kJosephUpdate) keeps P within it, with and without
  // adaptation.
  FUZZ_CHECK(symmetric_psd(f.P(), std::max(scale, f.r_diag().template cast<double>().sum())));
  return true;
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
