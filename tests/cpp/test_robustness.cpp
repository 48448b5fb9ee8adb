// test_robustness.cpp — inputs at the edges, for double and float: the cases the fuzzers
// (tests/fuzz) and the property tests (tests/test_properties.py) found, kept as regressions (the
// float AKFs' covariance among them), and
// the workspace boundary, where the model must report a singularity instead of a number.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>

#include <cmath>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <vector>

#include "deltaest/sim.hpp"

namespace deltaest {
namespace {

template <typename S>
class Robustness : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(Robustness, Scalars);

// Found by tests/test_properties.py: e = (0, 0, max) gave τ = +inf with kOk, and the derivative
// state kept the infinity for every later sample. k_p e alone overflows (25 · max = +inf).
TYPED_TEST(Robustness, PdControllerRefusesAnOverflowingTorqueAndKeepsItsState) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  PdController<S> pd, twin;
  V3 tau, tau_twin;
  const V3 e0(S(0.1), S(-0.2), S(0.05));
  ASSERT_EQ(pd.step(e0, tau), Status::kOk);
  ASSERT_EQ(twin.step(e0, tau_twin), Status::kOk);
  for (const S big : {std::numeric_limits<S>::max(), std::numeric_limits<S>::lowest()}) {
    V3 out = V3::Constant(S(7));
    EXPECT_EQ(pd.step(V3(0, 0, big), out), Status::kNumericalFailure);
    EXPECT_EQ(out, V3::Constant(S(7)));
  }
  // The refused samples left no trace: the following ones equal the twin's, bit for bit.
  for (int k = 1; k <= 20; ++k) {
    const V3 e = e0 * S(1.0 / k);
    ASSERT_EQ(pd.step(e, tau), Status::kOk);
    ASSERT_EQ(twin.step(e, tau_twin), Status::kOk);
    EXPECT_TRUE(tau.allFinite());
    EXPECT_EQ(tau, tau_twin) << "sample " << k;
  }
}

// The workspace boundary straight below the base: all three arms stretched along their
// forearms, |p − joint_i| = La + Lb with joint_i at distance R = f − r from the axis, so
//   p* = (0, 0, z*),  z* = −√((La + Lb)² − R²)  (−0.61335 m for Table 2),
// and cos θ* = −R/(La + Lb), sin θ* = −z*/(La + Lb). There b_i = a_i·c_i' = 0: J = A⁻¹B is
// singular, and so is the AMB's J⁻¹ (eq. 33). Computed, b_i is rounding noise: near the double
// root of IK's acos an error ε in C/ρ moves θ by √(2ε), and FK's discriminant vanishes the same
// way. Before the serial test's threshold was set above that noise (Tolerance::kSerialSingular),
// the AMB returned ζ̂ of about 1e6–1e7 N·m here with kOk.
template <typename S>
struct Boundary {
  DeltaParams<S> q;
  double r = double(q.f) - double(q.r), l = double(q.la) + double(q.lb);
  double z_star = -std::sqrt(l * l - r * r);
  double theta_star = std::atan2(-z_star / l, -r / l);
};

TYPED_TEST(Robustness, AmbAtTheWorkspaceBoundaryIsSingular) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  const Boundary<S> b;
  EXPECT_NEAR(b.z_star, -0.6133514, 1e-7);  // Table 2
  const DeltaRobot<S> robot;
  Amb<S> amb;
  const V3 dtheta = V3::Zero(), accel(S(0.5), S(-0.3), S(-9.0)), tau(S(0.2), S(0.1), S(-0.1));
  std::vector<V3> poses{V3::Constant(S(b.theta_star))};
  // The boundary pose through IK, and poses a few ulps above it (IK of points just outside
  // fails: kUnreachable).
  S z = S(b.z_star);
  for (int k = 0; k < 8; ++k, z = std::nextafter(z, S(0))) {
    V3 theta;
    if (robot.ik(V3(0, 0, z), theta) == Status::kOk) poses.push_back(theta);
  }
  ASSERT_GE(poses.size(), 5u);
  for (const V3& theta : poses) {
    Mat3<S> J;
    EXPECT_EQ(robot.jacobian(theta, J), Status::kSingular) << theta.transpose();
    const V3 before = amb.estimate();
    EXPECT_EQ(amb.step(theta, dtheta, accel, tau), Status::kSingular) << theta.transpose();
    EXPECT_EQ(amb.estimate(), before);
  }
}

// Just inside the boundary the pose is regular, and the AMB inverts eq. 32 exactly on noise-free
// data: a = J θ̈ + J̇ θ̇ and τ = Ī θ̈ + ζ give back ζ (eq. 33). Along the axis, a distance δ inside
// bends the forearm by about √(2(La + Lb)δ/(La Lb)): 1.3e-4 rad for δ = 1 nm (double), 4e-2 rad for
// δ = 0.1 mm (float), some 500 and 7 times the serial threshold.
TYPED_TEST(Robustness, AmbJustInsideTheBoundaryRecoversTheDisturbance) {
  using S = TypeParam;
  const Boundary<S> b;
  const bool is_double = std::is_same_v<S, double>;
  const double inside = is_double ? 1e-9 : 1e-4;
  const double tol = is_double ? 1e-8 : 1e-4;  // N·m; J⁻¹ is large here (|J⁻¹| ≈ 1e5 rad/m)
  const DeltaRobot<double> robot_d;
  Amb<S> amb;
  for (const double x : {0.0, 1e-10, -3e-10}) {
    Vec3<double> theta;
    ASSERT_EQ(robot_d.ik(Vec3<double>(x, 0, b.z_star + inside), theta), Status::kOk);
    const Vec3<double> dtheta(0.2, -0.1, 0.3), ddtheta(1.0, -2.0, 0.5), zeta(0.3, -0.2, 0.1);
    KinematicsData<double> kin;
    ASSERT_EQ(robot_d.kinematics(theta, dtheta, kin), Status::kOk);
    const Vec3<double> accel = kin.J * ddtheta + kin.Jdot * dtheta;       // eq. 32
    const Vec3<double> tau = robot_d.nominal_inertia() * ddtheta + zeta;  // eq. 2
    ASSERT_EQ(amb.step(theta.cast<S>(), dtheta.cast<S>(), accel.cast<S>(), tau.cast<S>()),
              Status::kOk)
        << "x = " << x;
    const double err = (amb.estimate().template cast<double>() - zeta).cwiseAbs().maxCoeff();
    EXPECT_LE(err, tol) << "x = " << x;
    std::printf("[ measured ] %s, %g m inside, x = %g: |error| = %.3g N m\n",
                is_double ? "double" : "float", inside, x, err);
  }
}

// Found by tests/fuzz/fuzz_akf (docs/realtime.md, "Found so far" (3)): in float, the correction
// P = P⁻ − Wᵀ W loses P's small eigenvalues to cancellation when R ≪ H P⁻ Hᵀ, and the error is
// carried from sample to sample until P is indefinite (or S is, and the step fails). Here
// R(0) = 10⁻⁶, P(0) = 10⁶, Q(0) = 10⁻⁶ on smooth measurements: with P⁻ − Wᵀ W
// (Akf<float, false>) the smallest eigenvalue reaches −1 times the largest and a step fails
// within the first samples; the Joseph form, the float default (detail::kJosephUpdate), keeps
// λ_min ≥ −64·9·ε_f·λ_max (the fuzz harnesses' bound) at every sample, every step succeeds, and
// x̂ stays near the double filter's. Eigenvalues in double.
double smallest_eigenvalue_ratio(const StateMat<float>& P) {
  const Eigen::SelfAdjointEigenSolver<StateMat<double>> eig(P.cast<double>(),
                                                            Eigen::EigenvaluesOnly);
  return eig.eigenvalues().minCoeff() / eig.eigenvalues().cwiseAbs().maxCoeff();
}

struct AdversarialRun {
  double worst_ratio = 1;   // min over the samples of λ_min/max|λ| of P
  int failed_steps = 0;     // steps that did not return kOk
  double max_x_error = 0;   // max |x̂ − x̂_double| over the samples where both succeeded
};

template <typename Filter>
AdversarialRun run_adversarial(int steps) {
  using DoubleFilter = Akf<double>;  // the reference run: P⁻ − Wᵀ W is accurate in double
  AkfConfig<float> c;
  c.adaptive = false;
  c.r0.setConstant(1e-6f);
  c.p0.setConstant(1e6f);
  c.q0.setConstant(1e-6f);
  AkfConfig<double> cd;
  cd.adaptive = false;
  cd.r0.setConstant(double(c.r0(0)));
  cd.p0.setConstant(double(c.p0(0)));
  cd.q0.setConstant(double(c.q0(0)));
  const float inertia = 0.05f, dt = 1e-3f;
  Filter f;
  DoubleFilter d;
  EXPECT_EQ(f.configure(c, inertia, dt), Status::kOk);
  EXPECT_EQ(d.configure(cd, double(inertia), double(dt)), Status::kOk);
  AdversarialRun out;
  for (int k = 0; k < steps; ++k) {
    const double t = k * double(dt);
    MeasVec<float> z;
    Vec3<float> u;
    for (int j = 0; j < kJoints; ++j) {
      z(j) = float(0.3 * std::sin(3 * t + j));
      z(kJoints + j) = float(0.9 * std::cos(3 * t + j));
      u(j) = float(std::sin(t + j));
    }
    const bool ok = f.step(z, u) == Status::kOk;
    EXPECT_EQ(d.step(z.cast<double>(), u.cast<double>()), Status::kOk);
    out.failed_steps += ok ? 0 : 1;
    out.worst_ratio = std::min(out.worst_ratio, smallest_eigenvalue_ratio(f.P()));
    if (ok) {
      out.max_x_error = std::max(
          out.max_x_error, (f.x().template cast<double>() - d.x()).cwiseAbs().maxCoeff());
    }
  }
  return out;
}

template <typename Downdate, typename Joseph>
void expect_joseph_form_stays_psd() {
  const double tol = 64.0 * kStates * double(std::numeric_limits<float>::epsilon());
  const AdversarialRun old_form = run_adversarial<Downdate>(3000);
  const AdversarialRun joseph = run_adversarial<Joseph>(3000);
  std::printf("[ measured ] P⁻ − WᵀW: min λ_min/λ_max %.3g, %d failed steps; Joseph: %.3g, %d "
              "failed, max |x − x_double| %.3g\n",
              old_form.worst_ratio, old_form.failed_steps, joseph.worst_ratio,
              joseph.failed_steps, joseph.max_x_error);
  // The input is adversarial: the former update goes indefinite beyond the bound.
  EXPECT_LT(old_form.worst_ratio, -tol);
  EXPECT_GE(joseph.worst_ratio, -tol);
  EXPECT_EQ(joseph.failed_steps, 0);
  EXPECT_LT(joseph.max_x_error, 1e-2);  // |x| is O(1) here
}

TEST(FloatCovariance, JosephFormStaysPositiveSemidefiniteWhereTheDowndateDoesNot) {
  expect_joseph_form_stays_psd<Akf<float, false>, Akf<float>>();
}

TEST(FloatCovariance, DecoupledJosephFormStaysPositiveSemidefiniteWhereTheDowndateDoesNot) {
  expect_joseph_form_stays_psd<AkfDecoupled<float, false>, AkfDecoupled<float>>();
}

}  // namespace
}  // namespace deltaest
