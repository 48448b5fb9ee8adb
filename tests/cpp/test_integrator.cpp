// test_integrator.cpp — the plant's integrators (integrator.hpp) against closed-form solutions of
// linear second-order systems with an input held per interval and changed at every boundary,
// against fine-step RK4 on a friction-like nonlinear system, and on the Delta plant itself; the
// bookkeeping of evaluations and the unchanged state after a failure. For double and float.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "deltaest/simulation/integrator.hpp"
#include "deltaest/simulation/plant.hpp"

namespace deltaest {
namespace {

template <typename Scalar>
struct Precision;
template <>
struct Precision<double> {
  static constexpr double kTolerance = 1e-10;  // integrator tolerance
  static constexpr double kExact = 1e-9;       // allowed error against the exact solution
};
template <>
struct Precision<float> {
  static constexpr float kTolerance = 1e-5f;
  static constexpr float kExact = 2e-4f;
};

template <typename Scalar>
class IntegratorTest : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(IntegratorTest, Scalars);

constexpr double kT = 1e-3;  // interval (sample) length [s]

/// Three decoupled linear systems θ̈ = −ω² θ − 2ζω θ̇ + u, the exact propagation over an
/// interval with u held:
///   joint 0: underdamped oscillator (ω = 60 rad/s, ζ = 0.1),
///   joint 1: overdamped, stiff (ω = 20 rad/s, ζ = 120: eigenvalues −4800 and −0.083 s⁻¹),
///   joint 2: pure damping θ̈ = −λ θ̇ + u with λ = 5000 s⁻¹, as the friction slope near θ̇ = 0.
struct Linear {
  double w2[3] = {3600.0, 400.0, 0.0};  // ω²
  double c[3] = {2 * 0.1 * 60.0, 2 * 120.0 * 20.0, 5000.0};  // 2ζω (or λ)

  Eigen::Vector3d uu = Eigen::Vector3d::Zero();  ///< the input held over the interval

  /// Exact state after time t from (x0, v0) under the held u, per joint (double).
  void exact(double t, Eigen::Vector3d& x, Eigen::Vector3d& v) const {
    for (int i = 0; i < 3; ++i) {
      if (w2[i] == 0.0) {  // θ̈ = −λθ̇ + u
        const double lam = c[i], vinf = uu(i) / lam, e = std::exp(-lam * t);
        x(i) += vinf * t + (v(i) - vinf) * (1 - e) / lam;
        v(i) = vinf + (v(i) - vinf) * e;
        continue;
      }
      // Roots of s² + c s + ω² = 0, shift by the equilibrium u/ω².
      const double xe = uu(i) / w2[i], y0 = x(i) - xe, dy0 = v(i);
      const double disc = c[i] * c[i] / 4 - w2[i];
      if (disc < 0) {
        const double sig = -c[i] / 2, wd = std::sqrt(-disc), e = std::exp(sig * t);
        const double A = y0, B = (dy0 - sig * y0) / wd;
        const double cs = std::cos(wd * t), sn = std::sin(wd * t);
        x(i) = xe + e * (A * cs + B * sn);
        v(i) = e * (sig * (A * cs + B * sn) + wd * (-A * sn + B * cs));
      } else {
        const double r1 = -c[i] / 2 + std::sqrt(disc), r2 = -c[i] / 2 - std::sqrt(disc);
        const double B = (dy0 - r1 * y0) / (r2 - r1), A = y0 - B;
        x(i) = xe + A * std::exp(r1 * t) + B * std::exp(r2 * t);
        v(i) = A * r1 * std::exp(r1 * t) + B * r2 * std::exp(r2 * t);
      }
    }
  }
};

template <typename Scalar>
struct LinearAccel {
  const Linear* sys;
  Status operator()(const Vec3<Scalar>& th, const Vec3<Scalar>& w, Vec3<Scalar>& a) const noexcept {
    for (int i = 0; i < 3; ++i) {
      a(i) = -Scalar(sys->w2[i]) * th(i) - Scalar(sys->c[i]) * w(i) + Scalar(sys->uu(i));
    }
    return Status::kOk;
  }
};

TYPED_TEST(IntegratorTest, DormandPrinceFollowsTheExactSolutionAcrossInputJumps) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  Linear sys;
  DormandPrinceConfig<Scalar> cfg;
  cfg.tolerance = Precision<Scalar>::kTolerance;
  DormandPrince<Scalar, 3> dp(cfg);
  IntegratorStats stats;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> du(-50.0, 50.0);
  Eigen::Vector3d x(0.3, -0.2, 0.1), v(0.0, 1.0, -2.0);
  V3 th = x.cast<Scalar>(), w = v.cast<Scalar>();
  double worst = 0;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    sys.uu = Eigen::Vector3d(du(rng), du(rng), du(rng));  // a new held input every interval
    ASSERT_EQ(dp.advance(LinearAccel<Scalar>{&sys}, th, w, Scalar(kT), stats), Status::kOk);
    sys.exact(kT, x, v);
    worst = std::max({worst, (th.template cast<double>() - x).cwiseAbs().maxCoeff(),
                      kT * (w.template cast<double>() - v).cwiseAbs().maxCoeff()});
  }
  EXPECT_LT(worst, double(Precision<Scalar>::kExact)) << "max |Δθ| (and T·|Δθ̇|) over the run";
  // Bookkeeping: one fresh evaluation per interval, six per step attempt (FSAL).
  EXPECT_EQ(stats.evaluations, n + 6 * (stats.accepted + stats.rejected));
  EXPECT_GE(stats.accepted, n);
}

TYPED_TEST(IntegratorTest, ErrorFallsWithTheTolerance) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  // Three lightly damped oscillators: no stiffness, and intervals of 20 ms, so the step
  // follows the tolerance alone (within a 1 ms interval the steps are capped by the interval).
  constexpr double kLong = 0.02;
  Linear sys{{3600.0, 900.0, 100.0}, {12.0, 6.0, 2.0}};
  sys.uu = Eigen::Vector3d(10.0, -5.0, 3.0);
  const auto run = [&](Scalar tol, std::int64_t& evals) {
    DormandPrinceConfig<Scalar> cfg;
    cfg.tolerance = tol;
    DormandPrince<Scalar, 3> dp(cfg);
    IntegratorStats stats;
    Eigen::Vector3d x(0.3, -0.2, 0.1), v(0.0, 1.0, -2.0);
    V3 th = x.cast<Scalar>(), w = v.cast<Scalar>();
    double worst = 0;
    for (int k = 0; k < 50; ++k) {
      EXPECT_EQ(dp.advance(LinearAccel<Scalar>{&sys}, th, w, Scalar(kLong), stats), Status::kOk);
      sys.exact(kLong, x, v);
      worst = std::max(worst, (th.template cast<double>() - x).cwiseAbs().maxCoeff());
    }
    evals = stats.evaluations;
    return worst;
  };
  std::int64_t loose_evals = 0, tight_evals = 0;
  const Scalar tight = Precision<Scalar>::kTolerance;
  const double loose_err = run(tight * 1000, loose_evals), tight_err = run(tight, tight_evals);
  EXPECT_GT(loose_err, 10 * tight_err);
  EXPECT_GT(tight_evals, loose_evals);
}

TYPED_TEST(IntegratorTest, ConstantAccelerationIsExactInOneStepPerInterval) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  const V3 a0(Scalar(2), Scalar(-1), Scalar(0.5));
  const auto accel = [&](const V3&, const V3&, V3& a) noexcept {
    a = a0;
    return Status::kOk;
  };
  DormandPrince<Scalar, 3> dp;
  IntegratorStats stats;
  V3 th = V3::Zero(), w = V3::Ones();
  const Scalar T = Scalar(kT);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(dp.advance(accel, th, w, T, stats), Status::kOk);
  const Scalar t = 5 * T;
  const V3 th_exact = V3::Ones() * t + a0 * (t * t / 2);
  EXPECT_LT((th - th_exact).cwiseAbs().maxCoeff(), 8 * std::numeric_limits<Scalar>::epsilon());
  EXPECT_EQ(stats.accepted, 5);
  EXPECT_EQ(stats.rejected, 0);
  EXPECT_EQ(stats.evaluations, 5 * 7);
}

/// θ̈ = −k θ − γ4 tanh(γ5 θ̇) − γ6 θ̇ + u (the friction of eq. 36 on a spring), input changing
/// every interval: Dormand–Prince against RK4 at h = 1 µs.
TEST(IntegratorFriction, DormandPrinceEqualsFineRk4OnSteepFriction) {
  using V3 = Vec3<double>;
  const V3 g4(60.0, 50.0, 40.0), g5(50.0, 100.0, 10.0), g6(90.0, 90.0, 90.0);  // per unit inertia
  V3 u = V3::Zero();
  const auto accel = [&](const V3& th, const V3& w, V3& a) noexcept {
    a = (-400.0 * th.array() - g4.array() * (g5.array() * w.array()).tanh() - g6.array() * w.array() +
         u.array())
            .matrix();
    return Status::kOk;
  };
  DormandPrince<double, 3> dp;  // default tolerance
  IntegratorStats s_dp, s_rk;
  V3 th_dp(0.05, -0.03, 0.02), w_dp = V3::Zero(), th_rk = th_dp, w_rk = w_dp;
  double worst = 0;
  int crossings = 0;
  const int n = 3000;
  for (int k = 0; k < n; ++k) {
    const double t = k * kT;
    u = V3(40 * std::sin(7 * t), 30 * std::sin(11 * t + 1), 20 * std::cos(5 * t));
    const V3 w_before = w_rk;
    ASSERT_EQ(dp.advance(accel, th_dp, w_dp, kT, s_dp), Status::kOk);
    ASSERT_EQ((rk4_interval<double, 3>(accel, th_rk, w_rk, kT, 1000, s_rk)), Status::kOk);
    crossings += int((w_before.array() * w_rk.array() < 0).count());
    worst = std::max(worst, (th_dp - th_rk).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(crossings, 10) << "the run must cross θ̇ = 0, where the friction is steep";
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(s_rk.evaluations, 4000 * n);
  // Stiffer than the Delta's joints (friction slopes up to 5090 s⁻¹ per unit inertia on every
  // joint): still far fewer evaluations than the 400 per interval of RK4 at 100 substeps.
  EXPECT_LT(s_dp.evaluations, 60 * n);
}

TYPED_TEST(IntegratorTest, FailureLeavesStateAndStepUnchanged) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  int calls = 0, fail_at = -1;
  const auto accel = [&](const V3& th, const V3& w, V3& a) noexcept {
    if (calls++ == fail_at) return Status::kSingular;
    a = -Scalar(3600) * th - Scalar(12) * w;
    return Status::kOk;
  };
  DormandPrince<Scalar, 3> dp;
  IntegratorStats stats;
  V3 th(Scalar(0.1), Scalar(0.2), Scalar(0.3)), w = V3::Zero();
  ASSERT_EQ(dp.advance(accel, th, w, Scalar(kT), stats), Status::kOk);
  const V3 th0 = th, w0 = w;
  const Scalar h0 = dp.proposed_step();
  for (int at : {0, 3, 6}) {  // first stage, an inner stage, the FSAL stage
    calls = 0;
    fail_at = at;
    EXPECT_EQ(dp.advance(accel, th, w, Scalar(kT), stats), Status::kSingular);
    EXPECT_EQ(th, th0);
    EXPECT_EQ(w, w0);
    EXPECT_EQ(dp.proposed_step(), h0);
  }
  // Too few step attempts allowed for the tolerance: kNumericalFailure, state unchanged.
  DormandPrinceConfig<Scalar> strict;
  strict.tolerance = Precision<Scalar>::kTolerance;
  strict.max_steps = 1;
  DormandPrince<Scalar, 3> tight(strict);
  const auto stiff = [&](const V3&, const V3& ww, V3& a) noexcept {
    a = -Scalar(1e5) * ww;
    return Status::kOk;
  };
  V3 w1 = V3::Ones();
  EXPECT_EQ(tight.advance(stiff, th, w1, Scalar(kT), stats), Status::kNumericalFailure);
  EXPECT_EQ(th, th0);
  EXPECT_EQ(w1, V3::Ones());
}

TYPED_TEST(IntegratorTest, ConfigurationChecks) {
  using Scalar = TypeParam;
  DormandPrinceConfig<Scalar> c;
  EXPECT_TRUE(c.validate().ok());
  for (Scalar bad : {Scalar(0), Scalar(-1), Scalar(1), std::numeric_limits<Scalar>::epsilon(),
                     std::numeric_limits<Scalar>::quiet_NaN()}) {
    c.tolerance = bad;
    EXPECT_STREQ(c.validate().field, "tolerance") << bad;
  }
  c = {};
  c.max_steps = 0;
  EXPECT_STREQ(c.validate().field, "max_steps");
  PlantConfig<Scalar> p;
  EXPECT_TRUE(p.validate().ok());
  p.integrator = Integrator::kDormandPrince;
  p.tolerance = Scalar(-1);
  EXPECT_EQ(describe(p.validate()),
            "tolerance must be finite, at least 16 machine epsilons and below 1, got -1");
}

// The plant runs the same check (double only: the file's plant tests instantiate Plant<double>).
TEST(PlantIntegrator, AnInvalidConfigurationIsRefusedNamingTheField) {
  try {
    Plant<double> plant(DeltaRobot<double>(), Friction<double>(), 1e-3, 0);
    FAIL() << "substeps = 0 accepted";
  } catch (const ConfigException& e) {
    EXPECT_STREQ(e.what(), "plant.substeps must be at least 1, got 0");
  }
}

/// The Delta plant under a torque that holds it against gravity plus a swing that drives the
/// joints through θ̇ = 0: Dormand–Prince against RK4 at 200 substeps (twice the default RK4
/// resolution) over 2 s.
TEST(PlantIntegrator, DormandPrinceEqualsRk4OnTheDeltaPlant) {
  using V3 = Vec3<double>;
  const DeltaRobot<double> robot;
  const Friction<double> friction;
  PlantConfig<double> dp_cfg;
  dp_cfg.integrator = Integrator::kDormandPrince;
  Plant<double> dp(robot, friction, kT, dp_cfg), rk(robot, friction, kT, 200);
  V3 theta0;
  ASSERT_EQ(robot.ik(V3(0.0, 0.0, -0.4), theta0), Status::kOk);
  ASSERT_EQ(dp.set_state(theta0, V3::Zero()), Status::kOk);
  ASSERT_EQ(rk.set_state(theta0, V3::Zero()), Status::kOk);
  double worst = 0;
  int crossings = 0;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    const double t = k * kT;
    // PD towards a swinging target on the RK4 plant's state (the same torque for both).
    const V3 target = theta0 + 0.2 * V3(std::sin(3 * t), std::sin(4 * t + 1), std::sin(5 * t + 2));
    const V3 tau = 25.0 * (target - rk.theta()) - 1.0 * rk.dtheta();
    const V3 w_before = rk.dtheta();
    ASSERT_EQ(dp.step(tau), Status::kOk);
    ASSERT_EQ(rk.step(tau), Status::kOk);
    crossings += int((w_before.array() * rk.dtheta().array() < 0).count());
    worst = std::max(worst, (dp.theta() - rk.theta()).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(crossings, 6);
  EXPECT_LT(worst, 1e-8);
  EXPECT_EQ(rk.stats().evaluations, 800 * (n));
  EXPECT_LT(dp.stats().evaluations, 40 * n);
}

}  // namespace
}  // namespace deltaest
