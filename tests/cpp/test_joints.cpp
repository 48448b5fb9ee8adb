// test_joints.cpp — the AKF, the decoupled AKF, the LFDM, the ESO and the momentum observer on N
// joints (N = 1 and 6, double and float; the instantiations the library compiles,
// src/estimation.cpp and src/observers.cpp), on N independent inertia plants
// Ī_j θ̈_j = τ_j − ζ_j with known constant disturbances ζ_j and per-joint inertias. Facts that need
// no reference:
//   - the plant moves exactly as the filter's model (eq. 8), without noise: the estimation error
//     obeys e(k+1) = (I − K H) A_d e(k), stable, so ζ̂ → ζ with zero steady-state error;
//   - without adaptation the joints do not interact: the 6-joint filter equals six 1-joint ones,
//     and the decoupled filter equals the full one;
//   - a filter built from one inertia equals one built from the same value per joint, bit for bit;
//   - bad per-joint inertias are named with their entry; failed steps leave the state unchanged;
//   - the LFDM gives exactly Z[ζ] = ζ (1 − e^(−σt)); the ESO, on the exact plant, ζ̂ → ζ;
//   - the momentum observer on the caller's model, on N coupled joints with a constant
//     inertia matrix: r answers a step of d as (1 − e^(−K_O t)) d, ζ̂ → ζ; bad inputs (a
//     non-finite value, an M with one triangle filled in, an indefinite M) change nothing.
// (No-allocation and noexcept of these instantiations: test_realtime.cpp, "Joints".)
//
// Tolerances: ζ̂ − ζ over the last of 4 s, relative to |ζ|: double 1e-12, float 2e-5 (observed
// 1.7e-15 / 1.3e-6, with and without adaptation); 6 joints vs 1 joint and decoupled vs full,
// adaptation off: double 1e-12, float 3e-5 (observed: the full filter equal to the bit,
// decoupled 1.8e-15 / 2.9e-6). The momentum observer: r against (1 − a^k) d, relative to max |d|,
// double 1e-12, float 2e-5 (observed 2.4e-15 / 2.3e-6); ζ̂ − ζ over the last 0.1 s, relative to
// max |ζ|, 1e-9 / 1e-5 (observed 1.6e-10, what is left of the lag e^(−20 s⁻¹ · 1.1 s), / 9.7e-7).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/estimation/momentum_observer.hpp"

namespace {

using namespace deltaest;

template <typename S> struct JointTol;
template <> struct JointTol<double> {
  static constexpr double kSteady = 1e-12;
  static constexpr double kMatch = 1e-12;
};
template <> struct JointTol<float> {
  static constexpr double kSteady = 2e-5;
  static constexpr double kMatch = 3e-5;
};

/// N independent joints, Ī_j θ̈_j = τ_j − ζ_j, advanced exactly as the AKF's model (eq. 8):
/// θ ← θ + T θ̇, θ̇ ← θ̇ + (T/Ī_j)(τ_j − ζ_j). Inertias 2⁻ʲ·4e-3 kg·m² (a factor 32 apart at
/// N = 6), disturbances ζ_j = 0.3 (−1)ʲ (j + 1) N·m, and τ_j = ζ_j + a_j sin(2π f_j t), so the
/// joints stay bounded and are excited at different frequencies.
template <typename S, int N>
struct InertiaPlants {
  using JVec = JointVec<S, N>;
  static constexpr S kT = S(1e-3);
  static constexpr double kAmplitude = 0.02;  ///< a_0 [N·m]; a_j = a_0 Ī_j/Ī_0
  JVec inertia, zeta, theta = JVec::Zero(), dtheta = JVec::Zero();
  InertiaPlants() {
    for (int j = 0; j < N; ++j) {
      inertia(j) = S(4e-3 * std::ldexp(1.0, -j));
      zeta(j) = S(0.3 * (j % 2 ? -1 : 1) * (j + 1));
    }
  }
  /// τ over [t_k, t_{k+1}].
  JVec torque(int k) const {
    JVec tau;
    for (int j = 0; j < N; ++j) {
      const double t = k * double(kT), f = 0.5 + 0.37 * j;
      tau(j) = zeta(j) + S(kAmplitude * std::ldexp(1.0, -j) * std::sin(2 * kPi * f * t));
    }
    return tau;
  }
  /// One sample with τ held: θ̈ = (τ − ζ)/Ī constant over it. `exact`: θ gains its T²θ̈/2 as
  /// well (the ESO's model, the exact solution); otherwise not (the AKF's model, eq. 8). θ̇ is
  /// exact, and linear over the sample, either way (the LFDM's first-order hold).
  void advance(const JVec& tau, bool exact = false) {
    const JVec acceleration = (tau - zeta).cwiseQuotient(inertia);
    theta += kT * dtheta;
    if (exact) theta += (kT * kT / 2) * acceleration;
    dtheta += kT * acceleration;
  }
  Eigen::Matrix<S, 2 * N, 1> z() const {
    Eigen::Matrix<S, 2 * N, 1> out;
    out << theta, dtheta;
    return out;
  }
};

/// `v` in scientific notation, for RecordProperty.
std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2e", v);
  return buf;
}

template <typename A, typename B>
bool same_bits(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  return a.size() == b.size() &&
         std::memcmp(a.derived().data(), b.derived().data(),
                     sizeof(typename A::Scalar) * std::size_t(a.size())) == 0;
}

/// The whole running state of `f` equals `s`, bit for bit.
template <typename Filter>
bool state_is(const Filter& f, const typename Filter::State& s) {
  return same_bits(f.x(), s.x) && same_bits(f.P(), s.P) && same_bits(f.q_diag(), s.q) &&
         same_bits(f.r_diag(), s.r) && same_bits(f.e_bar(), s.e_bar) &&
         same_bits(f.omega_bar(), s.omega_bar);
}

template <typename Filter>
class Joints : public ::testing::Test {};

// Each a class the library compiles (extern template): the tests instantiate no filter code.
using Filters = ::testing::Types<AkfN<double, 1>, AkfN<double, 6>, AkfN<float, 1>, AkfN<float, 6>,
                                 AkfDecoupledN<double, 6>, AkfDecoupledN<float, 6>>;
TYPED_TEST_SUITE(Joints, Filters);

TYPED_TEST(Joints, SizesFollowTheJointCount) {
  using F = TypeParam;
  constexpr int n = F::kJointCount;
  static_assert(F::kStateCount == 3 * n && F::kMeasurementCount == 2 * n);
  static_assert(std::is_same_v<typename F::SVec, typename F::Config::SVec>);
  F f;
  EXPECT_EQ(f.x().size(), 3 * n);
  EXPECT_EQ(f.P().rows(), 3 * n);
  EXPECT_EQ(f.r_diag().size(), 2 * n);
  EXPECT_EQ(f.estimate().size(), n);
}

TYPED_TEST(Joints, ConfigHasTable4InEveryEntry) {
  using S = typename TypeParam::JVec::Scalar;
  const typename TypeParam::Config c;
  EXPECT_TRUE((c.r0.array() == S(0.1)).all());
  EXPECT_TRUE((c.q0.array() == S(1e-3)).all());
  EXPECT_TRUE((c.p0.array() == S(100)).all());
  EXPECT_TRUE(c.x0.isZero() && c.e_bar0.isZero() && c.omega_bar0.isZero());
  EXPECT_EQ(c.n_r, S(1e6));
  EXPECT_EQ(c.n_q, S(1e6));
  EXPECT_TRUE(c.adaptive);
  EXPECT_TRUE(c.validate().ok());
}

TYPED_TEST(Joints, ConstantDisturbanceIsRecoveredWithZeroSteadyStateError) {
  using F = TypeParam;
  using S = typename F::JVec::Scalar;
  constexpr int n = F::kJointCount;
  for (const bool adaptive : {false, true}) {
    SCOPED_TRACE(adaptive ? "adaptive" : "fixed Q, R");
    InertiaPlants<S, n> plants;
    typename F::Config c;
    c.adaptive = adaptive;
    // Worst |ζ̂_j − ζ_j| over the last of 4 s, of this filter and of one whose joint 0 has 1.5 Ī_0:
    // its model then explains the joint's excitation a_0 sin(·) with ζ̂_0 = ζ_0 − 0.5 a_0 sin(·).
    F f(c, plants.inertia, plants.kT);
    typename F::JVec wrong = plants.inertia;
    wrong(0) *= S(1.5);
    F g(c, wrong, plants.kT);
    typename F::JVec worst = F::JVec::Zero(), worst_wrong = F::JVec::Zero();
    for (int k = 0; k < 4000; ++k) {
      const typename F::JVec tau = plants.torque(k);
      plants.advance(tau);
      ASSERT_EQ(f.step(plants.z(), tau), Status::kOk) << "k = " << k;
      ASSERT_EQ(g.step(plants.z(), tau), Status::kOk) << "k = " << k;
      if (k >= 3000) {
        worst = worst.cwiseMax((f.estimate() - plants.zeta).cwiseAbs());
        worst_wrong = worst_wrong.cwiseMax((g.estimate() - plants.zeta).cwiseAbs());
      }
    }
    double worst_relative = 0;
    for (int j = 0; j < n; ++j) {
      const double relative = double(worst(j)) / std::abs(double(plants.zeta(j)));
      worst_relative = std::max(worst_relative, relative);
      EXPECT_LE(relative, JointTol<S>::kSteady) << "joint " << j;
    }
    ::testing::Test::RecordProperty(adaptive ? "worst_relative_adaptive" : "worst_relative_fixed",
                                    sci(worst_relative));
    ::testing::Test::RecordProperty(adaptive ? "wrong_inertia_error_adaptive"
                                             : "wrong_inertia_error_fixed",
                                    sci(double(worst_wrong(0))));
    EXPECT_GT(double(worst_wrong(0)), 0.25 * plants.kAmplitude);  // the test can fail
  }
}

TYPED_TEST(Joints, BadPerJointInertiaIsNamedAndLeavesTheFilterUnchanged) {
  using F = TypeParam;
  using S = typename F::JVec::Scalar;
  constexpr int n = F::kJointCount;
  InertiaPlants<S, n> plants;
  F f(typename F::Config(), plants.inertia, plants.kT);
  ASSERT_EQ(f.step(plants.z(), plants.torque(0)), Status::kOk);
  const typename F::State before = f.state();
  typename F::JVec bad = plants.inertia;
  bad(n - 1) = S(-1);
  const ConfigError e = F::validate(typename F::Config(), bad, plants.kT);
  EXPECT_EQ(e.status, Status::kInvalidConfig);
  EXPECT_STREQ(e.field, "inertia");
  EXPECT_EQ(e.index, n - 1);
  EXPECT_EQ(e.value, -1.0);
  EXPECT_EQ(f.configure(typename F::Config(), bad, plants.kT), Status::kInvalidConfig);
  EXPECT_TRUE(state_is(f, before));
  EXPECT_TRUE(same_bits(f.inertias(), plants.inertia));
  typename F::Config short_memory;
  short_memory.q0(3 * n - 1) = S(0);
  const ConfigError q = F::validate(short_memory, plants.inertia, plants.kT);
  EXPECT_STREQ(q.field, "q0");
  EXPECT_EQ(q.index, 3 * n - 1);
}

TYPED_TEST(Joints, FailedStepsLeaveTheStateUnchanged) {
  using F = TypeParam;
  using S = typename F::JVec::Scalar;
  constexpr int n = F::kJointCount;
  InertiaPlants<S, n> plants;
  F f(typename F::Config(), plants.inertia, plants.kT);
  for (int k = 0; k < 50; ++k) {
    plants.advance(plants.torque(k));
    ASSERT_EQ(f.step(plants.z(), plants.torque(k)), Status::kOk);
  }
  const typename F::State before = f.state();
  typename F::MVec z = plants.z();
  z(2 * n - 1) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(f.step(z, plants.torque(50)), Status::kNonFiniteInput);
  EXPECT_TRUE(state_is(f, before));
  typename F::JVec u = plants.torque(50);
  u(0) = std::numeric_limits<S>::infinity();
  EXPECT_EQ(f.predict(u), Status::kNonFiniteInput);
  EXPECT_TRUE(state_is(f, before));
  // A finite but overflowing measurement: the innovation's outer product is not finite.
  const typename F::MVec huge = F::MVec::Constant(std::numeric_limits<S>::max() / 4);
  EXPECT_EQ(f.step(huge, plants.torque(50)), Status::kNumericalFailure);
  EXPECT_TRUE(state_is(f, before));
  // state() / restore() round trip; a non-finite state is refused.
  F g(typename F::Config(), plants.inertia, plants.kT);
  EXPECT_EQ(g.restore(before), Status::kOk);
  EXPECT_TRUE(state_is(g, before));
  typename F::State broken = before;
  broken.P(0, 0) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(g.restore(broken), Status::kNonFiniteInput);
  EXPECT_TRUE(state_is(g, before));
}

// ---- Facts across joint counts (double and float, adaptation off) ---------------------------

template <typename S>
class JointsAcross : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(JointsAcross, Scalars);

/// Without adaptation nothing couples the joints (A_d, B_d, H, Q(0), R(0), P(0) are per joint):
/// the 6-joint AKF and the 6-joint decoupled AKF equal six 1-joint AKFs, joint by joint.
TYPED_TEST(JointsAcross, SixJointsEqualSixSingleJoints) {
  using S = TypeParam;
  InertiaPlants<S, 6> plants;
  typename AkfN<S, 6>::Config c6;
  c6.adaptive = false;
  AkfN<S, 6> full(c6, plants.inertia, plants.kT);
  AkfDecoupledN<S, 6> dec(c6, plants.inertia, plants.kT);
  typename AkfN<S, 1>::Config c1;
  c1.adaptive = false;
  AkfN<S, 1> single[6];
  for (int j = 0; j < 6; ++j) single[j] = AkfN<S, 1>(c1, plants.inertia(j), plants.kT);
  double worst_full = 0, worst_dec = 0;
  for (int k = 0; k < 2000; ++k) {
    const JointVec<S, 6> tau = plants.torque(k);
    plants.advance(tau);
    const auto z = plants.z();
    ASSERT_EQ(full.step(z, tau), Status::kOk);
    ASSERT_EQ(dec.step(z, tau), Status::kOk);
    for (int j = 0; j < 6; ++j) {
      const Eigen::Matrix<S, 2, 1> zj(z(j), z(6 + j));
      ASSERT_EQ(single[j].step(zj, JointVec<S, 1>(tau(j))), Status::kOk);
      for (int a = 0; a < 3; ++a) {
        const double ref = double(single[j].x()(a));
        const double scale = std::max(1.0, std::abs(ref));
        worst_full = std::max(worst_full, std::abs(double(full.x()(6 * a + j)) - ref) / scale);
        worst_dec = std::max(worst_dec, std::abs(double(dec.x()(6 * a + j)) - ref) / scale);
      }
    }
  }
  this->RecordProperty("worst_full", sci(worst_full));
  this->RecordProperty("worst_decoupled", sci(worst_dec));
  EXPECT_LE(worst_full, JointTol<S>::kMatch);
  EXPECT_LE(worst_dec, JointTol<S>::kMatch);
}

/// The three-joint filter from one inertia and from the same inertia per joint: the same bits.
TYPED_TEST(JointsAcross, ScalarInertiaEqualsTheSamePerJointInertia) {
  using S = TypeParam;
  const S inertia = S(4.0258e-3), dt = S(1e-3);
  Akf<S> a(AkfConfig<S>(), inertia, dt);
  Akf<S> b(AkfConfig<S>(), Vec3<S>::Constant(inertia), dt);
  EXPECT_EQ(a.inertia(), inertia);
  EXPECT_TRUE(same_bits(b.inertias(), Vec3<S>(Vec3<S>::Constant(inertia))));
  InertiaPlants<S, 3> plants;
  for (int k = 0; k < 500; ++k) {
    const Vec3<S> tau = plants.torque(k);
    plants.advance(tau);
    ASSERT_EQ(a.step(plants.z(), tau), Status::kOk);
    ASSERT_EQ(b.step(plants.z(), tau), Status::kOk);
  }
  EXPECT_TRUE(state_is(a, b.state()));
}

/// The LFDM of N joints: with θ̇ linear over each sample and τ, ζ held, ζ_f is exactly Z[ζ]
/// (lfdm.hpp), for constant ζ from rest ζ (1 − e^(−σ t)) at t = kT, with σ_j and Ī_j per joint.
TYPED_TEST(JointsAcross, LfdmFiltersTheDisturbanceExactly) {
  using S = TypeParam;
  const auto check = [](auto plants) {
    constexpr int n = decltype(plants)::JVec::RowsAtCompileTime;
    LfdmConfig<S, n> c;
    for (int j = 0; j < n; ++j) c.sigma(j) = S(2 + 3 * j);
    Lfdm<S, n> lfdm(c, plants.inertia, plants.kT);
    EXPECT_TRUE(same_bits(lfdm.inertias(), plants.inertia));
    double worst = 0;
    for (int k = 0; k < 3000; ++k) {
      const auto tau = plants.torque(k);
      plants.advance(tau);
      ASSERT_EQ(lfdm.step(plants.dtheta, tau), Status::kOk);
      for (int j = 0; j < n; ++j) {
        const double want = double(plants.zeta(j)) *
                            -std::expm1(-double(c.sigma(j)) * double(plants.kT) * (k + 1));
        worst = std::max(worst, std::abs(double(lfdm.estimate()(j)) - want));
      }
    }
    EXPECT_LE(worst, (std::is_same_v<S, double> ? 1e-11 : 2e-4)) << n << " joints";
    // A bad per-joint inertia is named and leaves the estimator as it was.
    auto bad = plants.inertia;
    bad(n - 1) = S(0);
    const auto before = lfdm.state();
    EXPECT_EQ(lfdm.configure(c, bad, plants.kT), Status::kInvalidConfig);
    EXPECT_EQ((Lfdm<S, n>::validate(c, bad, plants.kT).index), n - 1);
    EXPECT_TRUE(same_bits(lfdm.state().y_v, before.y_v));
  };
  check(InertiaPlants<S, 1>());
  check(InertiaPlants<S, 6>());
}

/// The ESO of N joints on the exact plant (its own model): the error obeys e_k = (I − L H) Φ e_{k−1}
/// with all eigenvalues β = e^(−ω_o T) < 1, so ζ̂ → ζ with zero steady-state error.
TYPED_TEST(JointsAcross, EsoRecoversAConstantDisturbance) {
  using S = TypeParam;
  const auto check = [](auto plants) {
    constexpr int n = decltype(plants)::JVec::RowsAtCompileTime;
    Eso<S, n> eso(EsoConfig<S, n>(), plants.inertia, plants.kT);
    EXPECT_TRUE(same_bits(eso.inertias(), plants.inertia));
    // Φ of each joint holds its own T/Ī_j.
    EXPECT_EQ(eso.transition(n - 1)(1, 2), -(plants.kT / plants.inertia(n - 1)));
    typename Eso<S, n>::JVec worst = Eso<S, n>::JVec::Zero();
    for (int k = 0; k < 2000; ++k) {
      const auto tau = plants.torque(k);
      plants.advance(tau, /*exact=*/true);
      ASSERT_EQ(eso.step(plants.theta, tau), Status::kOk);
      if (k >= 1000) worst = worst.cwiseMax((eso.estimate() - plants.zeta).cwiseAbs());
    }
    for (int j = 0; j < n; ++j) {
      EXPECT_LE(double(worst(j)), (std::is_same_v<S, double> ? 1e-9 : 2e-3) *
                                      std::abs(double(plants.zeta(j))))
          << n << " joints, joint " << j;
    }
    const auto before = eso.state();
    auto nan = plants.theta;
    nan(0) = std::numeric_limits<S>::quiet_NaN();
    EXPECT_EQ(eso.step(nan, plants.torque(0)), Status::kNonFiniteInput);
    EXPECT_TRUE(same_bits(eso.state().estimate, before.estimate));
  };
  check(InertiaPlants<S, 1>());
  check(InertiaPlants<S, 6>());
}

// ---- The momentum observer on the caller's model -------------------------------------------

/// N coupled joints M θ̈ = τ − G − d with a constant inertia M = diag(Ī_j) + s sᵀ (symmetric
/// positive definite, every joint coupled to every other; s_j = √Ī_j / 2), so C = 0, and a
/// constant gravity G. With τ and d held over a sample, θ̇ advances exactly (in double) by
/// T M⁻¹(τ − G − d), so p = M θ̇ changes by T (τ − G − d) and the observer's d_k is d itself:
/// a step of d at sample k₀ gives r_k = (1 − a^(k − k₀ + 1)) d, and ζ̂ → τ − Ī θ̈.
template <int N>
struct CoupledJoints {
  using JVec = JointVec<double, N>;
  using JMat = Eigen::Matrix<double, N, N>;
  static constexpr double kT = 1e-3;
  JVec inertia, G, d, gain, dtheta = JVec::Zero();
  JMat M;
  CoupledJoints() {
    JVec s;
    for (int j = 0; j < N; ++j) {
      inertia(j) = 4e-3 * std::ldexp(1.0, -j);
      s(j) = std::sqrt(inertia(j)) / 2;
      G(j) = 0.1 * (j + 1);
      d(j) = 0.3 * (j % 2 ? -1 : 1) * (j + 1) * std::ldexp(1.0, -j);
      gain(j) = 20.0 + 12.0 * j;
    }
    M = JMat(inertia.asDiagonal()) + s * s.transpose();
  }
  /// τ over sample k (G and d compensated from k₀ on, plus a swing per joint).
  JVec torque(int k, int k0) const {
    JVec tau = G + (k >= k0 ? d : JVec::Zero());
    for (int j = 0; j < N; ++j) tau(j) += 0.02 * inertia(j) / inertia(0) * std::sin(0.013 * k * (j + 1));
    return tau;
  }
  JVec acceleration(const JVec& tau, bool disturbed) const {
    return M.llt().solve(tau - G - (disturbed ? d : JVec::Zero()));
  }
};

template <typename Observer>
class MomentumJoints : public ::testing::Test {};
using MomentumObservers =
    ::testing::Types<MomentumObserverN<double, 1>, MomentumObserverN<double, 6>,
                     MomentumObserverN<float, 1>, MomentumObserverN<float, 6>>;
TYPED_TEST_SUITE(MomentumJoints, MomentumObservers);

TYPED_TEST(MomentumJoints, ResidualAnswersADisturbanceStepOnCoupledJoints) {
  using F = TypeParam;
  using S = typename F::JVec::Scalar;
  constexpr int n = F::kJointCount;
  const CoupledJoints<n> plant0;
  CoupledJoints<n> plant = plant0;
  typename F::Config config;
  config.gain = plant.gain.template cast<S>();
  F observer(config, typename F::JVec(plant.inertia.template cast<S>()), S(plant.kT));
  const typename F::JMat M = plant.M.template cast<S>();
  const typename F::JMat C = F::JMat::Zero();
  const int k0 = 100, samples = 1300;
  double worst_residual = 0, worst_zeta = 0;
  typename CoupledJoints<n>::JVec tau_prev = plant.G;
  for (int k = 0; k < samples; ++k) {
    // Sample k: θ̇_k after τ_prev (and d from sample k₀ on) held over [t_{k−1}, t_k].
    const bool disturbed = k >= k0;
    if (k > 0) plant.dtheta += plant.kT * plant.acceleration(tau_prev, disturbed);
    ASSERT_EQ(observer.step(plant.dtheta.template cast<S>(), tau_prev.template cast<S>(), M, C,
                            plant.G.template cast<S>()),
              Status::kOk);
    for (int j = 0; j < n; ++j) {
      const double lag = disturbed ? 1 - std::pow(std::exp(-plant.gain(j) * plant.kT), k - k0 + 1) : 0;
      worst_residual = std::max(
          worst_residual, std::abs(double(observer.residual()(j)) - lag * plant.d(j)) / plant.d.cwiseAbs().maxCoeff());
    }
    if (k >= samples - 100) {  // e^(−20·1.1) ≈ 3e-10: the lag has died out
      const typename CoupledJoints<n>::JVec zeta =
          tau_prev - plant.inertia.cwiseProduct(plant.acceleration(tau_prev, true));
      worst_zeta = std::max(worst_zeta, (observer.estimate().template cast<double>() - zeta)
                                            .cwiseAbs().maxCoeff() / zeta.cwiseAbs().maxCoeff());
    }
    tau_prev = plant.torque(k + 1, k0);
  }
  const bool dbl = std::is_same_v<S, double>;
  EXPECT_LT(worst_residual, dbl ? 1e-12 : 2e-5) << n << " joints";
  EXPECT_LT(worst_zeta, dbl ? 1e-9 : 1e-5) << n << " joints";
  this->RecordProperty("worst_residual", sci(worst_residual));
  this->RecordProperty("worst_zeta", sci(worst_zeta));
}

TYPED_TEST(MomentumJoints, BadInputsAndConfigurationLeaveTheStateUnchanged) {
  using F = TypeParam;
  using S = typename F::JVec::Scalar;
  using JVec = typename F::JVec;
  using JMat = typename F::JMat;
  constexpr int n = F::kJointCount;
  const CoupledJoints<n> plant;
  const JVec inertia = plant.inertia.template cast<S>(), G = plant.G.template cast<S>();
  const JMat M = plant.M.template cast<S>(), C = JMat::Constant(S(0.01));
  F observer(typename F::Config(), inertia, S(plant.kT));
  ASSERT_EQ(observer.step(JVec::Zero(), G, M, C, G), Status::kOk);
  ASSERT_EQ(observer.step(JVec::Constant(S(0.01)), G, M, C, G), Status::kOk);
  const auto before = observer.state();
  const auto unchanged = [&] {
    const auto now = observer.state();
    return same_bits(now.residual, before.residual) && same_bits(now.momentum, before.momentum) &&
           same_bits(now.beta, before.beta) && same_bits(now.estimate, before.estimate) &&
           now.started == before.started;
  };
  const S nan = std::numeric_limits<S>::quiet_NaN();
  JVec v_nan = G;
  v_nan(n - 1) = nan;
  JMat m_nan = M;
  m_nan(n - 1, 0) = nan;
  EXPECT_EQ(observer.step(v_nan, G, M, C, G), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step(G, v_nan, M, C, G), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step(G, G, m_nan, C, G), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step(G, G, M, m_nan, G), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step(G, G, M, C, v_nan), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step_products(G, G, M, v_nan, G, G), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step_products(G, G, M, G, v_nan, G), Status::kNonFiniteInput);
  if constexpr (n > 1) {
    // One triangle filled in (as a model library may return M): not symmetric.
    const JMat upper = M.template triangularView<Eigen::Upper>();
    EXPECT_EQ(observer.step(G, G, upper, C, G), Status::kInvalidInput);
  }
  EXPECT_EQ(observer.step(G, G, JMat(-M), C, G), Status::kNumericalFailure);  // not positive definite
  EXPECT_TRUE(unchanged());

  typename F::Config bad;
  bad.gain(n - 1) = S(-1);
  const ConfigError e = F::validate(bad, inertia, S(plant.kT));
  EXPECT_EQ(e.status, Status::kInvalidConfig);
  EXPECT_STREQ(e.field, "gain");
  EXPECT_EQ(e.index, n - 1);
  JVec bad_inertia = inertia;
  bad_inertia(0) = S(0);
  EXPECT_STREQ(F::validate(typename F::Config(), bad_inertia, S(plant.kT)).field, "inertia");
  EXPECT_STREQ(F::validate(typename F::Config(), inertia, S(0)).field, "dt");
  EXPECT_EQ(observer.configure(bad, inertia, S(plant.kT)), Status::kInvalidConfig);
  EXPECT_EQ(observer.configure(typename F::Config(), bad_inertia, S(plant.kT)),
            Status::kInvalidConfig);
  EXPECT_TRUE(unchanged());
  EXPECT_TRUE(same_bits(observer.inertias(), inertia));
}

}  // namespace
