// test_estimators.cpp — the AKF (structured, decoupled), LFDM and AMB estimators, for double and
// float: the structured AKF against its plain transcription, exact closed-form cases, error
// handling with untouched state and covariance invariants. (No-allocation, noexcept and
// determinism of the step functions are tested in test_realtime.cpp.)
//
// Tolerances (relative, max-norm over a quantity, at every step unless stated):
//   structured Akf vs AkfNaive ........ double 1e-12, float 1e-3 (observed ≤ 2e-13 / 1.1e-4;
//                                       float drifts most under fast adaptation, where R(k)
//                                       adapts down to 1e-7 and S becomes ill-conditioned)
//   AkfDecoupled vs Akf, adaptive off . double 1e-12, float 1e-3 (observed 1e-18 / 7e-10)
//   LFDM vs exact Z[ζ] ................ double 1e-11, float 2e-4 (absolute, N·m, ζ = O(1))
//   LFDM at rest vs (1 − e^(−σkT)) τ .. 100 ε |τ| (observed ≤ 21 ε |τ|)
//   AMB vs true ζ on model data ....... double 1e-9,  float 2e-3 (absolute, N·m, ζ = O(1))
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "../../bench/akf_naive.hpp"  // the plain transcription (not installed)
#include "deltaest/control/control_loop.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/format.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/simulation/noise.hpp"

namespace {

using namespace deltaest;

template <typename S> struct Tol;
template <> struct Tol<double> {
  static constexpr double kMatch = 1e-12;  // structured vs naive, decoupled vs full (no adapt.)
  static constexpr double kLfdm = 1e-11;
  static constexpr double kAmb = 1e-9;
};
template <> struct Tol<float> {
  static constexpr double kMatch = 1e-3;
  static constexpr double kLfdm = 2e-4;
  static constexpr double kAmb = 2e-3;
};

/// The plant facts of these tests: Ī of the Table 2 robot and T = 1 ms.
template <typename S>
S table2_inertia() {
  return DeltaRobot<S>().nominal_inertia();
}
template <typename S>
constexpr S kT = S(1e-3);

/// ‖a − b‖∞ / ‖b‖∞ (absolute when b = 0).
template <typename A, typename B>
double max_rel(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  const double diff = static_cast<double>((a - b).cwiseAbs().maxCoeff());
  const double scale = static_cast<double>(b.cwiseAbs().maxCoeff());
  return scale > 0 ? diff / scale : diff;
}

/// SplitMix64 (docs/simulation.md), uniform in (−0.5, 0.5].
class Noise {
 public:
  explicit Noise(std::uint64_t seed) : state_(seed) {}
  double operator()() {
    state_ += 0x9E3779B97F4A7C15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return static_cast<double>((z >> 11) + 1) * 0x1p-53 - 0.5;
  }

 private:
  std::uint64_t state_;
};

/// Realistic AKF input on the inertia plant Ī θ̈ + ζ = τ: smooth sinusoidal θ and ζ per joint,
/// θ measured with uniform noise (±5e-5 rad) and θ̇ pseudo-measured by the backward difference
/// of the measured θ, as in docs/simulation.md.
template <typename S>
struct AkfData {
  std::vector<MeasVec<S>> z;
  std::vector<Vec3<S>> u;
  std::vector<Vec3<double>> zeta;  // true ζ

  explicit AkfData(int n, std::uint64_t seed = 7) {
    const double T = 1e-3, inertia = table2_inertia<double>();
    Noise noise(seed);
    Vec3<double> prev = Vec3<double>::Zero();
    for (int k = 0; k < n; ++k) {
      const double t = k * T;
      MeasVec<S> zk;
      Vec3<S> uk;
      Vec3<double> zeta_k;
      for (int j = 0; j < kJoints; ++j) {
        const double w = 2 * kPi * (0.5 + 0.2 * j), amp = 0.3;
        const double theta = amp * std::sin(w * t + j);
        const double ddtheta = -amp * w * w * std::sin(w * t + j);
        zeta_k(j) = 0.5 * std::sin(2 * kPi * 0.3 * t + j) + 0.2 + 0.1 * j;
        const double theta_m = theta + 1e-4 * noise();
        zk(j) = static_cast<S>(theta_m);
        zk(kJoints + j) = static_cast<S>(k == 0 ? 0.0 : (theta_m - prev(j)) / T);
        prev(j) = theta_m;
        uk(j) = static_cast<S>(inertia * ddtheta + zeta_k(j));
      }
      z.push_back(zk);
      u.push_back(uk);
      zeta.push_back(zeta_k);
    }
  }
};

/// The full filter state, for bit-for-bit comparisons.
template <typename S>
struct Snapshot {
  StateVec<S> x;
  StateMat<S> P;
  StateVec<S> q;
  MeasVec<S> r;
  MeasVec<S> e_bar;
  StateVec<S> omega_bar;

  template <typename F>
  explicit Snapshot(const F& f)
      : x(f.x()), P(f.P()), q(f.q_diag()), r(f.r_diag()), e_bar(f.e_bar()),
        omega_bar(f.omega_bar()) {}
  bool operator==(const Snapshot& o) const {
    return x == o.x && P == o.P && q == o.q && r == o.r && e_bar == o.e_bar &&
           omega_bar == o.omega_bar;
  }
};

/// Adaptation that is fast enough to change Q and R substantially within 5 s, with P(0) small
/// enough that eq. 14 keeps R(k) positive (see IndefiniteRUpdateIsReported).
template <typename S>
AkfConfig<S> fast_adaptation() {
  AkfConfig<S> c;
  c.n_r = c.n_q = S(200);
  c.p0.setConstant(S(0.01));
  return c;
}

template <typename S>
class EstimatorTest : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(EstimatorTest, Scalars);

// ============================================================================================
// Configuration
// ============================================================================================

TEST(AkfConfig, DefaultsAreThoseOfThePaper) {
  const AkfConfig<double> c;
  EXPECT_TRUE((c.r0.array() == 0.1).all());      // Table 4: R(0) = 0.1 I6
  EXPECT_TRUE((c.q0.array() == 0.001).all());    // Q(0) = 0.001 I9
  EXPECT_TRUE((c.p0.array() == 100.0).all());    // P(0) = 100 I9
  EXPECT_TRUE(c.x0.isZero(0) && c.e_bar0.isZero(0) && c.omega_bar0.isZero(0));
  EXPECT_EQ(c.n_r, 1e6);
  EXPECT_EQ(c.n_q, 1e6);
  EXPECT_TRUE(c.adaptive);
  EXPECT_TRUE(c.validate().ok());
  const LfdmConfig<double> l;
  EXPECT_TRUE((l.sigma.array() == 5.0).all());
  EXPECT_TRUE(l.validate().ok());
  // Default-constructed estimators: T = 1 ms and Ī of the Table 2 robot (docs/conventions.md).
  const Akf<double> akf;
  const AkfDecoupled<double> dec;
  const Lfdm<double> lfdm;
  EXPECT_EQ(akf.dt(), 1e-3);
  EXPECT_NEAR(akf.inertia(), 4.0258e-3, 1e-7);
  EXPECT_EQ(akf.inertia(), DeltaRobot<double>().nominal_inertia());
  EXPECT_EQ(dec.dt(), 1e-3);
  EXPECT_EQ(dec.inertia(), akf.inertia());
  EXPECT_EQ(lfdm.dt(), 1e-3);
  EXPECT_EQ(lfdm.inertia(), akf.inertia());
}

/// `e` reports `field` (entry `index`) with `value` (NaN matches NaN) and a requirement.
template <typename S>
void expect_error(const ConfigError& e, const char* field, int index, S value) {
  EXPECT_EQ(e.status, Status::kInvalidConfig) << field;
  EXPECT_STREQ(e.field, field);
  EXPECT_EQ(e.index, index) << field;
  if (std::isnan(value)) {
    EXPECT_TRUE(std::isnan(e.value)) << field;
  } else {
    EXPECT_EQ(e.value, double(value)) << field;
  }
  EXPECT_STRNE(e.requirement, "") << field;
}

TYPED_TEST(EstimatorTest, InvalidAkfConfigIsRejectedNamingTheField) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  struct Case {
    const char* field;
    int index;
    S value;
    void (*spoil)(AkfConfig<S>&, S);
  };
  const Case cases[] = {
      {"n_r", -1, S(1), [](AkfConfig<S>& c, S v) { c.n_r = v; }},
      {"n_q", -1, inf, [](AkfConfig<S>& c, S v) { c.n_q = v; }},
      {"r0", 4, S(0), [](AkfConfig<S>& c, S v) { c.r0(4) = v; }},
      {"q0", 8, S(-1e-3), [](AkfConfig<S>& c, S v) { c.q0(8) = v; }},
      {"p0", 0, inf, [](AkfConfig<S>& c, S v) { c.p0(0) = v; }},
      {"x0", 6, nan, [](AkfConfig<S>& c, S v) { c.x0(6) = v; }},
      {"e_bar0", 2, -inf, [](AkfConfig<S>& c, S v) { c.e_bar0(2) = v; }},
      {"omega_bar0", 3, nan, [](AkfConfig<S>& c, S v) { c.omega_bar0(3) = v; }},
  };
  const S inertia = table2_inertia<S>(), T = kT<S>;
  for (const Case& c : cases) {
    AkfConfig<S> config;
    c.spoil(config, c.value);
    expect_error(config.validate(), c.field, c.index, c.value);
    expect_error(Akf<S>::validate(config, inertia, T), c.field, c.index, c.value);
    EXPECT_THROW((Akf<S>{config, inertia, T}), ConfigException) << c.field;
    EXPECT_THROW((AkfDecoupled<S>{config, inertia, T}), ConfigException) << c.field;
    EXPECT_THROW((bench::AkfNaive<S>{config, inertia, T}), ConfigException) << c.field;
    try {
      Akf<S> f(config, inertia, T);
    } catch (const ConfigException& e) {  // the exception carries the error and its text
      EXPECT_STREQ(e.error().field, c.field);
      EXPECT_EQ(std::string(e.what()), describe(e.error()));
    }
  }
  // The plant facts, reported under the argument names.
  expect_error(Akf<S>::validate(AkfConfig<S>(), S(-1), T), "inertia", -1, S(-1));
  expect_error(Akf<S>::validate(AkfConfig<S>(), inertia, S(0)), "dt", -1, S(0));
  expect_error(AkfDecoupled<S>::validate(AkfConfig<S>(), inertia, nan), "dt", -1, nan);
  AkfConfig<S> fine;
  fine.x0(0) = S(-3);  // any finite initial state is allowed
  fine.e_bar0(5) = S(-1);
  EXPECT_TRUE(fine.validate().ok());
  EXPECT_NO_THROW((Akf<S>{fine, inertia, T}));
}

TEST(ConfigError, DescribeNamesThePathAndTheValue) {
  AkfConfig<double> akf;
  akf.n_r = 1;
  EXPECT_EQ(describe(akf.validate()), "n_r must be finite and greater than 1, got 1");
  ControlLoopConfig<double> loop;
  loop.akf = akf;
  EXPECT_EQ(describe(loop.validate()), "akf.n_r must be finite and greater than 1, got 1");
  loop = ControlLoopConfig<double>();
  loop.gain.k_t(2) = 1.5;
  EXPECT_EQ(describe(loop.validate()), "controller.k_t[2] must be in (0, 1], got 1.5");
  loop = ControlLoopConfig<double>();
  loop.lfdm.sigma(1) = -1e-9;
  EXPECT_EQ(describe(loop.validate()), "lfdm.sigma[1] must be finite and positive, got -1e-09");
  EXPECT_EQ(describe(ControlLoop<double>::validate(0.0, ControlLoopConfig<double>())),
            "dt must be finite and positive, got 0");
  EXPECT_EQ(describe(ConfigError{}), "");
  EXPECT_STREQ(to_string(Status::kInvalidConfig), "configuration value is invalid");
}

/// A filter stepped a while; configure() with `bad` must return kInvalidConfig and leave it
/// bit-identical, with `good` must rebuild it at its initial values.
template <typename S, typename F>
void expect_configure_is_atomic(const AkfConfig<S>& bad, const AkfConfig<S>& good) {
  F f, twin;
  const AkfData<S> data(50);
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
    ASSERT_EQ(twin.step(data.z[k], data.u[k]), Status::kOk);
  }
  const S inertia = f.inertia(), T = f.dt();
  EXPECT_EQ(f.configure(bad, inertia, T), Status::kInvalidConfig);
  EXPECT_EQ(f.configure(good, S(-1), T), Status::kInvalidConfig);
  EXPECT_EQ(f.configure(good, inertia, S(0)), Status::kInvalidConfig);
  EXPECT_TRUE(Snapshot<S>(f) == Snapshot<S>(twin));
  EXPECT_EQ(f.inertia(), inertia);
  EXPECT_EQ(f.dt(), T);
  ASSERT_EQ(f.step(data.z[0], data.u[0]), Status::kOk);  // still the same filter
  ASSERT_EQ(twin.step(data.z[0], data.u[0]), Status::kOk);
  EXPECT_TRUE(Snapshot<S>(f) == Snapshot<S>(twin));
  ASSERT_EQ(f.configure(good, S(2) * inertia, S(2) * T), Status::kOk);
  EXPECT_EQ(f.inertia(), S(2) * inertia);
  EXPECT_EQ(f.dt(), S(2) * T);
  EXPECT_TRUE(Snapshot<S>(f) == Snapshot<S>(F(good, S(2) * inertia, S(2) * T)));
}

TYPED_TEST(EstimatorTest, ConfigureValidatesAndLeavesTheFilterUnchangedOnFailure) {
  using S = TypeParam;
  AkfConfig<S> bad;
  bad.n_q = S(0.5);
  AkfConfig<S> good;
  good.p0.setConstant(S(1));
  expect_configure_is_atomic<S, Akf<S>>(bad, good);
  expect_configure_is_atomic<S, AkfDecoupled<S>>(bad, good);
}

TYPED_TEST(EstimatorTest, InvalidLfdmConfigIsRejectedNamingTheField) {
  using S = TypeParam;
  const S inertia = table2_inertia<S>(), T = kT<S>;
  LfdmConfig<S> c;
  c.sigma(1) = S(0);
  expect_error(c.validate(), "sigma", 1, S(0));
  EXPECT_THROW((Lfdm<S>{c, inertia, T}), ConfigException);
  expect_error(Lfdm<S>::validate(LfdmConfig<S>(), inertia, std::numeric_limits<S>::infinity()),
               "dt", -1, std::numeric_limits<S>::infinity());
  expect_error(Lfdm<S>::validate(LfdmConfig<S>(), S(0), T), "inertia", -1, S(0));
  EXPECT_THROW((Lfdm<S>{LfdmConfig<S>(), S(0), T}), ConfigException);
  // configure(): unchanged on failure, rebuilt on success.
  Lfdm<S> lfdm, twin;
  const Vec3<S> v(S(0.1), S(-0.2), S(0.3)), tau(S(1), S(2), S(3));
  ASSERT_EQ(lfdm.step(v, tau), Status::kOk);
  ASSERT_EQ(twin.step(v, tau), Status::kOk);
  EXPECT_EQ(lfdm.configure(c, inertia, T), Status::kInvalidConfig);
  EXPECT_EQ(lfdm.configure(LfdmConfig<S>(), inertia, S(-1)), Status::kInvalidConfig);
  ASSERT_EQ(lfdm.step(v, tau), Status::kOk);
  ASSERT_EQ(twin.step(v, tau), Status::kOk);
  EXPECT_EQ(lfdm.estimate(), twin.estimate());
  EXPECT_EQ(lfdm.dt(), T);
  LfdmConfig<S> other;
  other.sigma.setConstant(S(7));
  ASSERT_EQ(lfdm.configure(other, S(2) * inertia, T), Status::kOk);
  EXPECT_TRUE(lfdm.estimate().isZero(0));  // at rest again
  EXPECT_EQ(lfdm.config().sigma, other.sigma);
  EXPECT_EQ(lfdm.inertia(), S(2) * inertia);
}

TYPED_TEST(EstimatorTest, ControlLoopTakesTheInertiaOfItsRobot) {
  using S = TypeParam;
  DeltaParams<S> p;
  p.la = S(0.25);
  p.ma = S(0.4);
  const DeltaRobot<S> robot(p);
  const S T = S(2e-3);
  const ControlLoop<S> loop(robot, T, ControlLoopConfig<S>());
  // Ī = k_G² I_m + La²(m_a/3 + m_e + 2m_b/3) of this robot (0.0121 kg·m²), not Table 2's.
  const double expected = 0.01 * 0.01 * 81.6e-3 + 0.25 * 0.25 * (0.4 / 3 + 0.024 + 2 * 0.055 / 3);
  EXPECT_NEAR(double(loop.inertia()), expected, 1e-6 * expected);
  EXPECT_EQ(loop.akf().inertia(), robot.nominal_inertia());
  EXPECT_EQ(loop.akf_decoupled().inertia(), robot.nominal_inertia());
  EXPECT_EQ(loop.lfdm().inertia(), robot.nominal_inertia());
  EXPECT_EQ(loop.amb().robot().nominal_inertia(), robot.nominal_inertia());
  EXPECT_EQ(loop.akf().dt(), T);
  EXPECT_EQ(loop.lfdm().dt(), T);
  EXPECT_EQ(loop.pd().dt(), T);
  EXPECT_THROW((ControlLoop<S>(robot, S(0), ControlLoopConfig<S>())), ConfigException);
  ControlLoop<S> other;
  ControlLoopConfig<S> bad;
  bad.pd.kp(0) = S(-1);
  EXPECT_EQ(other.configure(robot, T, bad), Status::kInvalidConfig);
  EXPECT_EQ(other.dt(), kT<S>);  // unchanged: still the default loop
  EXPECT_EQ(other.inertia(), table2_inertia<S>());
  EXPECT_EQ(describe(ControlLoop<S>::validate(T, bad)),
            "controller.kp[0] must be finite and non-negative, got -1");
  ASSERT_EQ(other.configure(robot, T, ControlLoopConfig<S>()), Status::kOk);
  EXPECT_EQ(other.inertia(), robot.nominal_inertia());
}

// ============================================================================================
// AKF: structured vs plain transcription
// ============================================================================================

template <typename S>
void expect_akf_matches_naive(const AkfConfig<S>& config, const AkfData<S>& data) {
  Akf<S> fast(config, table2_inertia<S>(), kT<S>);
  bench::AkfNaive<S> naive(config, table2_inertia<S>(), kT<S>);
  const double tol = Tol<S>::kMatch;
  double worst = 0;
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    ASSERT_EQ(fast.step(data.z[k], data.u[k]), Status::kOk) << "step " << k;
    ASSERT_EQ(naive.step(data.z[k], data.u[k]), Status::kOk) << "step " << k;
    const double errs[] = {max_rel(fast.x(), naive.x()),
                           max_rel(fast.estimate(), naive.estimate()),
                           max_rel(fast.P(), naive.P()),
                           max_rel(fast.q_diag(), naive.q_diag()),
                           max_rel(fast.r_diag(), naive.r_diag()),
                           max_rel(fast.e_bar(), naive.e_bar()),
                           max_rel(fast.omega_bar(), naive.omega_bar())};
    for (double e : errs) worst = std::max(worst, e);
    ASSERT_LE(worst, tol) << "step " << k;
  }
  // The run is not vacuous: the filter tracks ζ, and adaptation moved Q and R.
  EXPECT_LT((fast.estimate().template cast<double>() - data.zeta.back()).cwiseAbs().maxCoeff(),
            0.05);
  if (config.adaptive) {
    EXPECT_GT(max_rel(fast.q_diag(), config.q0), 1e-4);
    EXPECT_GT(max_rel(fast.r_diag(), config.r0), 1e-4);
  } else {
    EXPECT_EQ(fast.q_diag(), config.q0);
    EXPECT_EQ(fast.r_diag(), config.r0);
  }
}

TYPED_TEST(EstimatorTest, AkfMatchesNaiveTranscriptionAdaptive) {
  using S = TypeParam;
  expect_akf_matches_naive(AkfConfig<S>(), AkfData<S>(5000));
}

TYPED_TEST(EstimatorTest, AkfMatchesNaiveTranscriptionNotAdaptive) {
  using S = TypeParam;
  AkfConfig<S> c;
  c.adaptive = false;
  expect_akf_matches_naive(c, AkfData<S>(5000));
}

TYPED_TEST(EstimatorTest, AkfMatchesNaiveTranscriptionFastAdaptation) {
  using S = TypeParam;
  expect_akf_matches_naive(fast_adaptation<S>(), AkfData<S>(5000, 11));
}

// The two forms of eq. 18, P⁻ − Wᵀ W and the Joseph form (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ as a
// Gram matrix (detail::joseph_update), are equal in exact arithmetic: on the same data the
// filters that use them agree to rounding, in double and in float, full and decoupled, with and
// without adaptation. Tolerances: double 1e-10 (observed ≤ 1e-13, printed), float kMatch.
template <typename S, typename Downdate, typename Joseph>
void expect_forms_agree(const AkfConfig<S>& c, const AkfData<S>& data) {
  Downdate a(c, table2_inertia<S>(), kT<S>);
  Joseph b(c, table2_inertia<S>(), kT<S>);
  const double tol = std::is_same_v<S, double> ? 1e-10 : Tol<S>::kMatch;
  double worst = 0;
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    ASSERT_EQ(a.step(data.z[k], data.u[k]), Status::kOk);
    ASSERT_EQ(b.step(data.z[k], data.u[k]), Status::kOk);
    worst = std::max({worst, max_rel(b.x(), a.x()), max_rel(b.P(), a.P()),
                      max_rel(b.q_diag(), a.q_diag()), max_rel(b.r_diag(), a.r_diag())});
    ASSERT_LE(worst, tol) << "step " << k;
    ASSERT_TRUE(b.P() == b.P().transpose()) << "step " << k;
  }
  std::printf("[ measured ] Joseph form against P⁻ − WᵀW: max relative difference %.3g\n", worst);
}

TYPED_TEST(EstimatorTest, JosephFormEqualsTheDowndateToRounding) {
  using S = TypeParam;
  AkfConfig<S> fixed;
  fixed.adaptive = false;
  for (const AkfConfig<S>& c : {AkfConfig<S>(), fixed, fast_adaptation<S>()}) {
    const AkfData<S> data(3000, 5);
    expect_forms_agree<S, Akf<S, false>, Akf<S, true>>(c, data);
    expect_forms_agree<S, AkfDecoupled<S, false>, AkfDecoupled<S, true>>(c, data);
  }
  // The defaults: the Joseph form in float, P⁻ − Wᵀ W in double.
  static_assert(detail::kJosephUpdate<float> && !detail::kJosephUpdate<double>);
  static_assert(std::is_same_v<Akf<S>, Akf<S, detail::kJosephUpdate<S>>>);
}

// ============================================================================================
// Decoupled AKF
// ============================================================================================

TYPED_TEST(EstimatorTest, DecoupledEqualsFullFilterWithoutAdaptation) {
  using S = TypeParam;
  for (AkfConfig<S> c : {AkfConfig<S>(), fast_adaptation<S>()}) {
    c.adaptive = false;
    Akf<S> full(c, table2_inertia<S>(), kT<S>);
    AkfDecoupled<S> dec(c, table2_inertia<S>(), kT<S>);
    const AkfData<S> data(5000, 3);
    for (std::size_t k = 0; k < data.z.size(); ++k) {
      ASSERT_EQ(full.step(data.z[k], data.u[k]), Status::kOk);
      ASSERT_EQ(dec.step(data.z[k], data.u[k]), Status::kOk);
      ASSERT_LE(max_rel(dec.x(), full.x()), Tol<S>::kMatch) << "step " << k;
      ASSERT_LE(max_rel(dec.P(), full.P()), Tol<S>::kMatch) << "step " << k;
    }
    EXPECT_EQ(dec.q_diag(), full.q_diag());
    EXPECT_EQ(dec.r_diag(), full.r_diag());
    // Without adaptation the full filter's P keeps exactly zero cross-joint entries too.
    for (int a = 0; a < kStates; ++a) {
      for (int b = 0; b < kStates; ++b) {
        if (a % kJoints != b % kJoints) {
          EXPECT_EQ(full.P()(a, b), S(0));
          EXPECT_EQ(dec.P()(a, b), S(0));
        }
      }
    }
  }
}

TYPED_TEST(EstimatorTest, DecoupledApproximatesFullFilterWithAdaptation) {
  using S = TypeParam;
  // Observed over four seeds: with the paper's N = 1e6,
  // max |Δζ̂| = 2.4e-6 … 4.2e-6 N·m and the MSE of ζ̂ (after the first second) is unchanged to
  // 1e-4; with N = 200 (fast adaptation), max |Δζ̂| = 5.1e-3 … 5.5e-3 N·m and the decoupled
  // filter's MSE is 13.5 … 14.4 % higher: the cross-joint R terms it drops do help then.
  struct Case {
    AkfConfig<S> config;
    double max_diff;               // bound on max_k |ζ̂_dec − ζ̂_full| [N·m]
    double ratio_lo, ratio_hi;     // bounds on MSE_dec / MSE_full
  };
  // In float the first samples dominate max |Δζ̂|: with P(0) = 100 and R(0) = 0.1 the first
  // correction cancels P 100 → 0.1, which amplifies the two filters' different rounding paths by
  // p0/r0 = 10³ while |ζ̂| ≈ 1–4 N·m, so the bound adds 4 N·m · ε_float · 10³ ≈ 5e-4 (observed
  // 3e-5, at k = 3). Still ten times below the fast-adaptation effect of the second case. The
  // float filter's own accuracy is checked tightly elsewhere (FloatAgainstDouble.Akf: float
  // against double within κ(P)·ε_float, measured 1.1e-6 relative).
  const double rounding =
      std::is_same_v<S, float> ? 4.0 * double(std::numeric_limits<float>::epsilon()) * 1e3 : 0.0;
  const Case cases[] = {{AkfConfig<S>(), 1e-5 + rounding, 0.999, 1.001},
                        {fast_adaptation<S>(), 1e-2, 1.05, 1.25}};
  for (const Case& c : cases) {
    Akf<S> full(c.config, table2_inertia<S>(), kT<S>);
    AkfDecoupled<S> dec(c.config, table2_inertia<S>(), kT<S>);
    const AkfData<S> data(5000, 5);
    double diff = 0, mse_full = 0, mse_dec = 0;
    for (std::size_t k = 0; k < data.z.size(); ++k) {
      ASSERT_EQ(full.step(data.z[k], data.u[k]), Status::kOk);
      ASSERT_EQ(dec.step(data.z[k], data.u[k]), Status::kOk);
      const Vec3<double> zf = full.estimate().template cast<double>();
      const Vec3<double> zd = dec.estimate().template cast<double>();
      diff = std::max(diff, (zf - zd).cwiseAbs().maxCoeff());
      if (k >= 1000) {
        mse_full += (zf - data.zeta[k]).squaredNorm();
        mse_dec += (zd - data.zeta[k]).squaredNorm();
      }
    }
    EXPECT_LE(diff, c.max_diff) << "n_r = " << c.config.n_r;
    EXPECT_GE(mse_dec / mse_full, c.ratio_lo) << "n_r = " << c.config.n_r;
    EXPECT_LE(mse_dec / mse_full, c.ratio_hi) << "n_r = " << c.config.n_r;
    if constexpr (std::is_same_v<S, double>) {
      // The approximation is real: the dropped cross-joint terms do change the result.
      EXPECT_GT(diff, 1e-9) << "n_r = " << c.config.n_r;
    }
  }
}

// ============================================================================================
// Invariants and error handling (both AKF variants)
// ============================================================================================

/// P exactly symmetric at every step, positive definite every 50 steps: min eigenvalue above
/// `min_ratio` times the largest (0 = strictly positive).
template <typename S, typename F>
void expect_covariance_spd(const AkfConfig<S>& config, double min_ratio) {
  F f(config, table2_inertia<S>(), kT<S>);
  const AkfData<S> data(5000, 13);
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
    ASSERT_TRUE(f.P() == f.P().transpose()) << "P not exactly symmetric at step " << k;
    if (k % 50 == 0 || k + 1 == data.z.size()) {
      const Eigen::SelfAdjointEigenSolver<StateMat<S>> eig(f.P());
      const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
      ASSERT_GT(lo, min_ratio * hi) << "step " << k;
      if (min_ratio >= 0) {
        ASSERT_EQ(Eigen::LLT<StateMat<S>>(f.P()).info(), Eigen::Success) << "step " << k;
      }
    }
  }
}

TYPED_TEST(EstimatorTest, CovarianceStaysSymmetricPositiveDefinite) {
  using S = TypeParam;
  AkfConfig<S> fixed;
  fixed.adaptive = false;
  for (const AkfConfig<S>& c : {AkfConfig<S>(), fixed}) {
    expect_covariance_spd<S, Akf<S>>(c, 0.0);
    expect_covariance_spd<S, AkfDecoupled<S>>(c, 0.0);
  }
  // Fast adaptation drives R(k) down to ~1e-7 and P's smallest eigenvalue to ~2e-4 of its
  // largest (double). In float, P = P⁻ − Wᵀ W then loses that eigenvalue to cancellation
  // (observed down to −4e-8 of the largest): positive definite only to float rounding.
  const double ratio = std::is_same_v<S, double> ? 0.0 : -1e-6;
  expect_covariance_spd<S, Akf<S>>(fast_adaptation<S>(), ratio);
  expect_covariance_spd<S, AkfDecoupled<S>>(fast_adaptation<S>(), ratio);
}

template <typename S, typename F>
void expect_bad_input_leaves_state(const AkfConfig<S>& config) {
  F f(config, table2_inertia<S>(), kT<S>), twin(config, table2_inertia<S>(), kT<S>);
  const AkfData<S> data(300, 17);
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
    ASSERT_EQ(twin.step(data.z[k], data.u[k]), Status::kOk);
  }
  const Snapshot<S> before(f);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  for (int i = 0; i < kMeasurements; ++i) {
    MeasVec<S> z = data.z[200];
    z(i) = nan;
    EXPECT_EQ(f.step(z, data.u[200]), Status::kNonFiniteInput);
    z(i) = -inf;
    EXPECT_EQ(f.step(z, data.u[200]), Status::kNonFiniteInput);
  }
  for (int i = 0; i < kJoints; ++i) {
    Vec3<S> u = data.u[200];
    u(i) = inf;
    EXPECT_EQ(f.step(data.z[200], u), Status::kNonFiniteInput);
    EXPECT_EQ(f.predict(u), Status::kNonFiniteInput);
    u(i) = nan;
    EXPECT_EQ(f.predict(u), Status::kNonFiniteInput);
  }
  // Finite but huge: (e − ē)(e − ē)ᵀ overflows in eq. 14, so the result is not finite.
  MeasVec<S> huge = data.z[200];
  huge(3) = std::numeric_limits<S>::max() / 4;
  EXPECT_EQ(f.step(huge, data.u[200]), Status::kNumericalFailure);
  EXPECT_TRUE(Snapshot<S>(f) == before);
  // Nothing hidden changed either: the filter continues exactly like its untouched twin.
  for (int k = 200; k < 300; ++k) {
    ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
    ASSERT_EQ(twin.step(data.z[k], data.u[k]), Status::kOk);
  }
  EXPECT_TRUE(Snapshot<S>(f) == Snapshot<S>(twin));
}

TYPED_TEST(EstimatorTest, BadInputReturnsStatusAndLeavesStateBitIdentical) {
  using S = TypeParam;
  expect_bad_input_leaves_state<S, Akf<S>>(AkfConfig<S>());
  expect_bad_input_leaves_state<S, AkfDecoupled<S>>(AkfConfig<S>());
}

/// Smallest eigenvalue of P over its largest (P symmetric, computed in double).
template <typename S>
double min_eigen_ratio(const StateMat<S>& P) {
  const Eigen::SelfAdjointEigenSolver<StateMat<double>> eig(P.template cast<double>());
  return eig.eigenvalues().minCoeff() / eig.eigenvalues().maxCoeff();
}

TYPED_TEST(EstimatorTest, IndefiniteRUpdateIsGuarded) {
  using S = TypeParam;
  // With P(0) = 100 and R(0) = 0.1, eq. 14's −H P⁻ Hᵀ / N_R term makes R(k) indefinite in the
  // first samples when N_R < P(0)/R(0) = 1000 (here 50 and 100): followed literally, P of eq. 18
  // turns indefinite and the next S cannot be factorised. The safeguard uses the biased
  // estimate for those samples: every step succeeds, P stays positive semi-definite (to
  // rounding) at every sample, the guard acts in the first samples only, and the naive
  // transcription (which applies the same rule through Eigen's LLT) agrees.
  const S eps = std::numeric_limits<S>::epsilon();
  for (const S window : {S(50), S(100)}) {
    SCOPED_TRACE(double(window));
    AkfConfig<S> c;
    c.n_r = c.n_q = window;
    Akf<S> f(c, table2_inertia<S>(), kT<S>);
    AkfDecoupled<S> dec(c, table2_inertia<S>(), kT<S>);
    bench::AkfNaive<S> naive(c, table2_inertia<S>(), kT<S>);
    const AkfData<S> data(3000, 19);
    double worst_diff = 0;
    for (int k = 0; k < 3000; ++k) {
      const std::int64_t before = f.guarded_samples();
      ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk) << k;
      ASSERT_EQ(dec.step(data.z[k], data.u[k]), Status::kOk) << k;
      ASSERT_EQ(naive.step(data.z[k], data.u[k]), Status::kOk) << k;
      // The first sample is the indefinite one (R(0) − P(0)/N_R < 0); on these noisy data
      // the short window's R(k) later turns indefinite now and then as well.
      if (k == 0) {
        ASSERT_EQ(f.guarded_samples(), before + 1);
      }
      ASSERT_GE(min_eigen_ratio<S>(f.P()), -64 * eps) << "sample " << k;
      ASSERT_GE(min_eigen_ratio<S>(dec.P()), -64 * eps) << "sample " << k;
      worst_diff = std::max(worst_diff, double((f.x() - naive.x()).cwiseAbs().maxCoeff()));
    }
    EXPECT_GE(dec.guarded_samples(), 1);
    EXPECT_EQ(naive.guarded_samples(), f.guarded_samples());
    EXPECT_LT(worst_diff, (std::is_same_v<S, double> ? 1e-9 : 1e-2));
  }
  // With N_R well above P(0)/R(0) the guard never acts.
  Akf<S> paper;
  const AkfData<S> data(500, 19);
  for (int k = 0; k < 500; ++k) ASSERT_EQ(paper.step(data.z[k], data.u[k]), Status::kOk);
  EXPECT_EQ(paper.guarded_samples(), 0);
  paper.reset();
  EXPECT_EQ(paper.guarded_samples(), 0);
}

TYPED_TEST(EstimatorTest, GuardedSampleMatchesTheClosedForm) {
  using S = TypeParam;
  // One sample from x(0) = 0 with z = 0, u = 0, P(0) = p I, Q(0) = q I, R(0) = r I and N_R = 10:
  // e = ē = 0, and eq. 14 gives R(1) = α₁ r I − H P⁻ Hᵀ/N_R with diagonal entries α₁ r − P⁻_ii/10
  // ≈ 0.09 − 10 < 0, so the safeguard takes R = α₁ r I. Per joint, with c = −T/Ī,
  //   P⁻ = [[a, pT, 0], [pT, b, pc], [0, pc, p + q]],  a = p(1 + T²) + q,  b = p(1 + c²) + q,
  //   S = [[a + ρ, pT], [pT, b + ρ]] (ρ = α₁ r),  P = P⁻ − M S⁻¹ Mᵀ,  M = P⁻[:, 0:2],
  // S⁻¹ written out as the adjugate over the determinant.
  const double p = 100, q = 1e-3, r = 0.1, n = 10, T = 1e-3;
  const double inertia = double(table2_inertia<S>()), c = -T / inertia, rho = (n - 1) / n * r;
  const double a = p * (1 + T * T) + q, b = p * (1 + c * c) + q;
  Eigen::Matrix3d Pm;
  Pm << a, p * T, 0, p * T, b, p * c, 0, p * c, p + q;
  const Eigen::Matrix<double, 3, 2> M = Pm.leftCols<2>();
  const double det = (a + rho) * (b + rho) - p * T * p * T;
  Eigen::Matrix2d S_inv;
  S_inv << b + rho, -p * T, -p * T, a + rho;
  S_inv /= det;
  const Eigen::Matrix3d P_joint = Pm - M * S_inv * M.transpose();
  AkfConfig<S> cfg;
  cfg.p0.setConstant(S(p));
  cfg.q0.setConstant(S(q));
  cfg.r0.setConstant(S(r));
  cfg.n_r = cfg.n_q = S(n);
  Akf<S> f(cfg, table2_inertia<S>(), kT<S>);
  AkfDecoupled<S> dec(cfg, table2_inertia<S>(), kT<S>);
  ASSERT_EQ(f.step(MeasVec<S>::Zero(), Vec3<S>::Zero()), Status::kOk);
  ASSERT_EQ(dec.step(MeasVec<S>::Zero(), Vec3<S>::Zero()), Status::kOk);
  EXPECT_EQ(f.guarded_samples(), 1);
  EXPECT_EQ(dec.guarded_samples(), 1);
  const double tol = std::is_same_v<S, double> ? 1e-10 : 1e-3;  // relative to p
  for (const StateMat<S>* P : {&f.P(), &dec.P()}) {
    for (int i = 0; i < kStates; ++i) {
      for (int k = 0; k < kStates; ++k) {
        const double want = i % kJoints == k % kJoints ? P_joint(i / kJoints, k / kJoints) : 0.0;
        EXPECT_NEAR(double((*P)(i, k)), want, tol * p) << i << ", " << k;
      }
    }
  }
  EXPECT_TRUE(f.x().isZero(0));
  for (int i = 0; i < kMeasurements; ++i) {
    EXPECT_NEAR(double(f.r_diag()(i)), rho, tol * r);
    EXPECT_NEAR(double(dec.r_diag()(i)), rho, tol * r);
  }
}

TYPED_TEST(EstimatorTest, CholeskyMatchesEigenAndRejectsPivotsOutsideTheNormalRange) {
  using S = TypeParam;
  using M6 = Eigen::Matrix<S, 6, 6>;
  using V6 = Eigen::Matrix<S, 6, 1>;
  // Against Eigen's LLT on a random SPD matrix (κ ≈ 10²): L to 100 ε relative, 1/L_ii times L_ii
  // to a few ε (√d · (1/d) has two roundings more than 1/√d).
  const S eps = std::numeric_limits<S>::epsilon();
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  M6 b;
  for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = S(normal(rng));
  const M6 s = b * b.transpose() + M6::Identity();
  M6 a = s;
  V6 inv;
  ASSERT_TRUE(detail::cholesky_in_place(a, inv));
  const M6 l = a.template triangularView<Eigen::Lower>();
  const M6 l_ref = s.llt().matrixL();
  EXPECT_LT((l - l_ref).norm() / l_ref.norm(), 100 * eps);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(inv(i) * l(i, i), S(1), 4 * eps) << i;
  // The pivot range [min, 1/min]: both ends are accepted with finite, correct 1/L; zero,
  // negative, subnormal, too large, infinite and NaN pivots are refused.
  using M1 = Eigen::Matrix<S, 1, 1>;
  using V1 = Eigen::Matrix<S, 1, 1>;
  const S lo = std::numeric_limits<S>::min(), inf = std::numeric_limits<S>::infinity();
  for (const S d : {lo, S(1), S(1) / lo}) {
    M1 m = M1::Constant(d);
    V1 inv1;
    ASSERT_TRUE(detail::cholesky_in_place(m, inv1)) << d;
    EXPECT_NEAR(inv1(0) * std::sqrt(d), S(1), 4 * eps) << d;
  }
  for (const S d : {S(0), -lo, lo / 2, S(2) / lo, inf, std::numeric_limits<S>::quiet_NaN()}) {
    M1 m = M1::Constant(d);
    V1 inv1;
    EXPECT_FALSE(detail::cholesky_in_place(m, inv1)) << d;
  }
}

TYPED_TEST(EstimatorTest, PredictOnlyPropagatesTheModel) {
  using S = TypeParam;
  const AkfConfig<S> c;
  Akf<S> f(c, table2_inertia<S>(), kT<S>);
  bench::AkfNaive<S> naive(c, table2_inertia<S>(), kT<S>);
  AkfDecoupled<S> dec(c, table2_inertia<S>(), kT<S>);
  const AkfData<S> data(1000, 23);
  const S T = f.dt(), b = f.dt() / f.inertia();
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    if (k % 10 == 3) {  // every tenth sample is dropped
      const Snapshot<S> before(f);
      ASSERT_EQ(f.predict(data.u[k]), Status::kOk);
      ASSERT_EQ(naive.predict(data.u[k]), Status::kOk);
      ASSERT_EQ(dec.predict(data.u[k]), Status::kOk);
      // Eq. 9: θ ← θ + T θ̇, θ̇ ← θ̇ + (T/Ī)(u − ζ), ζ ← ζ.
      StateVec<S> expected = before.x;
      expected.template head<3>() += T * before.x.template segment<3>(3);
      expected.template segment<3>(3) += b * (data.u[k] - before.x.template tail<3>());
      ASSERT_LE(max_rel(f.x(), expected), 10 * std::numeric_limits<S>::epsilon());
      // Eq. 10 and nothing else: A_d leaves the ζ rows alone, so P_ζζ grows by exactly q_ζ;
      // Q, R, ē, ω̄ stay as they were.
      for (int j = 6; j < kStates; ++j) {
        ASSERT_NEAR(f.P()(j, j), before.P(j, j) + before.q(j),
                    4 * std::numeric_limits<S>::epsilon() * f.P()(j, j));
      }
      ASSERT_EQ(f.q_diag(), before.q);
      ASSERT_EQ(f.r_diag(), before.r);
      ASSERT_EQ(f.e_bar(), before.e_bar);
      ASSERT_EQ(f.omega_bar(), before.omega_bar);
      ASSERT_TRUE(f.P() == f.P().transpose());
    } else {
      ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
      ASSERT_EQ(naive.step(data.z[k], data.u[k]), Status::kOk);
      ASSERT_EQ(dec.step(data.z[k], data.u[k]), Status::kOk);
    }
    ASSERT_LE(max_rel(f.x(), naive.x()), Tol<S>::kMatch) << "step " << k;
    ASSERT_LE(max_rel(f.P(), naive.P()), Tol<S>::kMatch) << "step " << k;
    ASSERT_LE(max_rel(f.q_diag(), naive.q_diag()), Tol<S>::kMatch) << "step " << k;
    ASSERT_LE(max_rel(dec.x(), f.x()), 1e-3) << "step " << k;  // see the approximation test
  }
  // A run of dropped samples: P grows (P_ζζ by exactly q_ζ per sample), Q, R, ē, ω̄ stay.
  const Snapshot<S> before(dec);
  const int dropped = 50;
  for (int k = 0; k < dropped; ++k) ASSERT_EQ(dec.predict(data.u.back()), Status::kOk);
  EXPECT_GT(dec.P().trace(), before.P.trace());
  for (int j = 6; j < kStates; ++j) {
    EXPECT_NEAR(dec.P()(j, j), before.P(j, j) + dropped * before.q(j),
                dropped * 4 * std::numeric_limits<S>::epsilon() * dec.P()(j, j));
  }
  EXPECT_EQ(dec.q_diag(), before.q);
  EXPECT_EQ(dec.r_diag(), before.r);
  EXPECT_EQ(dec.e_bar(), before.e_bar);
  EXPECT_EQ(dec.omega_bar(), before.omega_bar);
}

template <typename S, typename F>
void expect_reset_restores(const AkfConfig<S>& c) {
  F f(c, table2_inertia<S>(), kT<S>), fresh(c, table2_inertia<S>(), kT<S>);
  const AkfData<S> data(500, 29);
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
  }
  ASSERT_FALSE(Snapshot<S>(f) == Snapshot<S>(fresh));
  f.reset();
  EXPECT_TRUE(Snapshot<S>(f) == Snapshot<S>(fresh));
  EXPECT_EQ(f.x(), c.x0);
  EXPECT_EQ(f.P(), StateMat<S>(c.p0.asDiagonal()));
  for (std::size_t k = 0; k < data.z.size(); ++k) {
    ASSERT_EQ(f.step(data.z[k], data.u[k]), Status::kOk);
    ASSERT_EQ(fresh.step(data.z[k], data.u[k]), Status::kOk);
  }
  EXPECT_TRUE(Snapshot<S>(f) == Snapshot<S>(fresh));
}

TYPED_TEST(EstimatorTest, ResetRestoresTheConfiguredInitialState) {
  using S = TypeParam;
  AkfConfig<S> c;
  c.x0(6) = S(0.3);
  c.p0(2) = S(7);
  c.e_bar0(1) = S(1e-3);
  c.omega_bar0(8) = S(-1e-3);
  expect_reset_restores<S, Akf<S>>(c);
  expect_reset_restores<S, AkfDecoupled<S>>(c);
}

// ============================================================================================
// LFDM
// ============================================================================================

TYPED_TEST(EstimatorTest, LfdmRecoversFilteredDisturbanceExactlyOnInertiaPlant) {
  using S = TypeParam;
  // Plant Ī θ̈ + ζ = τ with ζ and τ held over each sample: θ̇ is then exactly piecewise linear
  // and the LFDM output must equal Z[ζ] sampled, z_k = a z_{k−1} + (1 − a) ζ_k (exact ZOH).
  LfdmConfig<S> c;
  c.sigma = Vec3<S>(S(5), S(12), S(40));
  Lfdm<S> lfdm(c, table2_inertia<S>(), kT<S>);
  const double T = lfdm.dt(), inertia = lfdm.inertia();
  Noise noise(31);
  Vec3<double> v = Vec3<double>::Zero(), zf = Vec3<double>::Zero();
  Vec3<double> zeta = Vec3<double>::Zero(), tau = Vec3<double>::Zero();
  double worst = 0, scale = 0;
  for (int k = 0; k < 5000; ++k) {
    // At t_k: θ̇(t_k) after the interval [t_{k−1}, t_k] with ζ, τ held; step k sees τ of it.
    ASSERT_EQ(lfdm.step(v.cast<S>(), tau.cast<S>()), Status::kOk);
    for (int j = 0; j < kJoints; ++j) {
      worst = std::max(worst, std::abs(static_cast<double>(lfdm.estimate()(j)) - zf(j)));
      scale = std::max(scale, std::abs(zf(j)));
    }
    // Next interval: new piecewise-constant ζ and τ (ζ changes every 100 samples).
    if (k % 100 == 0) {
      for (int j = 0; j < kJoints; ++j) zeta(j) = 2 * noise();
    }
    for (int j = 0; j < kJoints; ++j) {
      tau(j) = zeta(j) + 0.5 * noise();  // zero-mean net torque keeps θ̇ bounded
      const double sigma = static_cast<double>(c.sigma(j));
      const double a = std::exp(-sigma * T);
      v(j) += T * (tau(j) - zeta(j)) / inertia;  // exact for τ − ζ held over T
      zf(j) = a * zf(j) + (1 - a) * zeta(j);     // exact Z[ζ] for ζ held over T
    }
  }
  EXPECT_GT(scale, 0.3);  // the reference is not trivially small
  EXPECT_LE(worst, Tol<S>::kLfdm);
}

TYPED_TEST(EstimatorTest, LfdmAtRestIsAFirstOrderLagOfTheTorque) {
  using S = TypeParam;
  // θ̇ ≡ 0 (τ = ζ): ζ_f = Z[τ] = (1 − e^(−σ k T)) τ after k steps of a constant τ.
  Lfdm<S> lfdm;
  const Vec3<S> tau(S(0.4), S(-1.2), S(2.5));
  for (int k = 1; k <= 2000; ++k) {
    ASSERT_EQ(lfdm.step(Vec3<S>::Zero(), tau), Status::kOk);
    const double gain = -std::expm1(-5.0 * 1e-3 * k);
    for (int j = 0; j < kJoints; ++j) {
      ASSERT_NEAR(lfdm.estimate()(j), gain * tau(j),
                  100 * std::numeric_limits<S>::epsilon() * std::abs(tau(j)))
          << "step " << k;
    }
  }
  lfdm.reset();
  EXPECT_TRUE(lfdm.estimate().isZero(0));
}

TYPED_TEST(EstimatorTest, LfdmRejectsNonFiniteInputWithStateUnchanged) {
  using S = TypeParam;
  Lfdm<S> lfdm, twin;
  const Vec3<S> v(S(0.1), S(-0.2), S(0.3)), tau(S(1), S(2), S(3));
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(lfdm.step(v * S(k), tau), Status::kOk);
    ASSERT_EQ(twin.step(v * S(k), tau), Status::kOk);
  }
  const Vec3<S> before = lfdm.estimate();
  Vec3<S> bad = v;
  bad(1) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(lfdm.step(bad, tau), Status::kNonFiniteInput);
  EXPECT_EQ(lfdm.step(v, Vec3<S>::Constant(std::numeric_limits<S>::infinity())),
            Status::kNonFiniteInput);
  EXPECT_EQ(lfdm.estimate(), before);
  ASSERT_EQ(lfdm.step(v, tau), Status::kOk);
  ASSERT_EQ(twin.step(v, tau), Status::kOk);
  EXPECT_EQ(lfdm.estimate(), twin.estimate());  // the hidden v_prev, y_τ, y_v were untouched
}

// ============================================================================================
// AMB
// ============================================================================================

TYPED_TEST(EstimatorTest, AmbIsExactOnNoiseFreeModelData) {
  using S = TypeParam;
  const DeltaRobot<double> robot_d;
  Amb<S> amb{DeltaRobot<S>()};
  Noise noise(37);
  int checked = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec3<double> theta(0.6 * noise(), 0.6 * noise(), 0.6 * noise());
    const Vec3<double> dtheta(4 * noise(), 4 * noise(), 4 * noise());
    const Vec3<double> ddtheta(60 * noise(), 60 * noise(), 60 * noise());
    const Vec3<double> zeta(2 * noise(), 2 * noise(), 2 * noise());
    KinematicsData<double> kin;
    ASSERT_EQ(robot_d.kinematics(theta, dtheta, kin), Status::kOk);
    const Vec3<double> accel = kin.J * ddtheta + kin.Jdot * dtheta;  // eq. 32
    const Vec3<double> tau = robot_d.nominal_inertia() * ddtheta + zeta;  // eq. 2
    ASSERT_EQ(amb.step(theta.cast<S>(), dtheta.cast<S>(), accel.cast<S>(), tau.cast<S>()),
              Status::kOk);
    EXPECT_LE((amb.estimate().template cast<double>() - zeta).cwiseAbs().maxCoeff(),
              Tol<S>::kAmb)
        << "sample " << i;
    ++checked;
  }
  EXPECT_EQ(checked, 200);
  amb.reset();
  EXPECT_TRUE(amb.estimate().isZero(0));
}

TYPED_TEST(EstimatorTest, AmbReportsSingularityAndKeepsItsEstimate) {
  using S = TypeParam;
  Amb<S> amb;
  const Vec3<S> theta0(S(0.1), S(-0.05), S(0.2)), dtheta(S(1), S(-1), S(0.5));
  const Vec3<S> accel(S(0.3), S(-0.2), S(1.0)), tau(S(0.5), S(0.4), S(-0.3));
  ASSERT_EQ(amb.step(theta0, dtheta, accel, tau), Status::kOk);
  const Vec3<S> before = amb.estimate();
  // cos θ_i = −(f − r)/La puts every elbow sphere centre on the z axis: the forearms all point
  // the same way and A (rows a_iᵀ) has rank one, a parallel singularity. Also slightly off it.
  const DeltaParams<S> p;
  const S theta_s = std::acos(-(p.f - p.r) / p.la);
  for (const S offset : {S(0), S(1e-6), S(-3e-6)}) {
    const Vec3<S> theta(theta_s + offset, theta_s - offset, theta_s + offset / 2);
    EXPECT_EQ(amb.step(theta, dtheta, accel, tau), Status::kSingular) << "offset " << offset;
    EXPECT_EQ(amb.estimate(), before);
  }
  // Non-finite input is reported before the model is evaluated.
  Vec3<S> bad = accel;
  bad(2) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(amb.step(theta0, dtheta, bad, tau), Status::kNonFiniteInput);
  EXPECT_EQ(amb.step(theta0, dtheta, accel, Vec3<S>::Constant(-std::numeric_limits<S>::infinity())),
            Status::kNonFiniteInput);
  EXPECT_EQ(amb.estimate(), before);
}

}  // namespace

namespace deltaest {
namespace {

/// 10⁶ steps (1000 s at 1 kHz) of noisy measurements of a moving joint under a varying torque:
/// every estimate finite, P exactly symmetric at every step and positive definite (checked by
/// Cholesky and eigenvalues every 10⁴ steps), for the full and the decoupled filter.
template <typename F>
void expect_million_steps_stay_spd() {
  F f{AkfConfig<double>(), table2_inertia<double>(), kT<double>};
  SplitMix64 noise(2026);
  for (int k = 0; k < 1'000'000; ++k) {
    const double t = 1e-3 * k;
    MeasVec<double> z;
    Vec3<double> u;
    for (int j = 0; j < kJoints; ++j) {
      z(j) = 0.3 * std::sin(2 * kPi * 0.5 * t + j) + 1e-4 * noise.normal();
      z(kJoints + j) = 0.3 * kPi * std::cos(2 * kPi * 0.5 * t + j) + 0.0316 * noise.normal();
      u(j) = 0.5 * std::sin(2 * kPi * 1.3 * t + 2 * j);
    }
    ASSERT_EQ(f.step(z, u), Status::kOk) << "step " << k;
    ASSERT_TRUE(f.x().allFinite()) << "step " << k;
    ASSERT_TRUE(f.P() == f.P().transpose()) << "step " << k;
    if (k % 10'000 == 0) {
      ASSERT_EQ(Eigen::LLT<StateMat<double>>(f.P()).info(), Eigen::Success) << "step " << k;
      const Eigen::SelfAdjointEigenSolver<StateMat<double>> eig(f.P());
      ASSERT_GT(eig.eigenvalues().minCoeff(), 0.0) << "step " << k;
    }
  }
}

TEST(AkfLongRun, MillionNoisyStepsKeepCovarianceSymmetricPositiveDefinite) {
  expect_million_steps_stay_spd<Akf<double>>();
  expect_million_steps_stay_spd<AkfDecoupled<double>>();
}

}  // namespace
}  // namespace deltaest
