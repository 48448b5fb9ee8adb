// test_observers.cpp — the momentum observer, the extended state observer (ESO) and the
// model-aided AKF, for double and float, on facts that need no reference implementation:
//   - momentum observer: with the exact model, the residual answers a step of external torque
//     as (1 − e^(−K_O t)) d, and ζ̂ then equals the true ζ (zero steady-state error); on the
//     caller's model (M, C, G of the Delta) it equals the Delta's own;
//   - ESO: the closed-form poles of its error dynamics, the error recursion they imply on an
//     exactly simulated inertia plant, and zero steady-state error for a constant ζ;
//   - model-aided AKF: ζ̂ → ζ for a constant external torque on the Delta plant;
//   - configuration errors and failed steps leave the state untouched.
// (No-allocation, noexcept and determinism are tested in test_realtime.cpp; the comparison with
// the NumPy reference is in tests/test_observers.py.)
//
// Tolerances (observed values in parentheses, double / float):
//   momentum residual vs (1 − e^(−K_O t)) d ... 2e-5 / 5e-4 relative to |d| (4.3e-6 / 8e-5: the
//                                               trapezoidal rule's O(T²) error of ∫β, the same
//                                               with 20 or 100 plant substeps)
//   momentum ζ̂ vs true ζ after 0.9 s ......... 1e-6 / 2e-5 N·m (2e-7 / 3e-7)
//   momentum on the caller's model vs the Delta's own, relative to max |ζ̂| ... 1e-12 / 1e-4
//   ESO characteristic polynomial vs (z − β)³ . 1e-12 / 1e-5
//   ESO error recursion (residual) ............ 1e-9 / 1e-3 relative to the initial error
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"
#include "deltaest/control/pd_controller.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/simulation/plant.hpp"

namespace {

using namespace deltaest;

template <typename S> struct Tol;
template <> struct Tol<double> {
  static constexpr double kResidual = 2e-5;
  static constexpr double kZeta = 1e-6;
  static constexpr double kPoly = 1e-12;
  static constexpr double kRecursion = 1e-9;
  static constexpr double kSamePath = 1e-12;
};
template <> struct Tol<float> {
  static constexpr double kResidual = 5e-4;
  static constexpr double kZeta = 2e-5;
  static constexpr double kPoly = 1e-5;
  static constexpr double kRecursion = 1e-3;
  static constexpr double kSamePath = 1e-4;
};

template <typename Derived>
bool same_bits(const Eigen::MatrixBase<Derived>& a, const Eigen::MatrixBase<Derived>& b) {
  const typename Derived::PlainObject pa = a, pb = b;
  return std::memcmp(pa.data(), pb.data(), sizeof(typename Derived::Scalar) * pa.size()) == 0;
}

/// [θ; θ̇] as the AKF's measurement (head/tail assignments: GCC 12 misreads Eigen's comma
/// initializer of a float 6-vector as out of bounds).
template <typename Scalar>
MeasVec<Scalar> measurement(const Vec3<Scalar>& theta, const Vec3<Scalar>& dtheta) {
  MeasVec<Scalar> z;
  z.template head<kJoints>() = theta;
  z.template tail<kJoints>() = dtheta;
  return z;
}

/// The whole observable state of a momentum observer, bit for bit.
template <typename Scalar>
bool same_state(const MomentumObserver<Scalar>& a, const MomentumObserver<Scalar>& b) {
  return same_bits(a.estimate(), b.estimate()) && same_bits(a.residual(), b.residual()) &&
         same_bits(a.momentum(), b.momentum()) && same_bits(a.poles(), b.poles()) &&
         same_bits(a.config().gain, b.config().gain) && a.dt() == b.dt();
}

/// The whole observable state of an ESO, bit for bit.
template <typename Scalar>
bool same_state(const Eso<Scalar>& a, const Eso<Scalar>& b) {
  bool gains = true;
  for (int i = 0; i < kJoints; ++i) gains = gains && same_bits(a.gain(i), b.gain(i));
  return gains && same_bits(a.estimate(), b.estimate()) && same_bits(a.theta(), b.theta()) &&
         same_bits(a.dtheta(), b.dtheta()) && same_bits(a.transition(), b.transition()) &&
         same_bits(a.config().bandwidth, b.config().bandwidth);
}

template <typename Scalar>
FrictionParams<Scalar> no_friction() {
  FrictionParams<Scalar> p;
  p.gamma1.setZero();
  p.gamma2.setZero();
  p.gamma3.setZero();
  p.gamma4.setZero();
  p.gamma5.setZero();
  p.gamma6.setZero();
  return p;
}

/// A closed-loop run on the friction-free Delta plant (the observers' model is then exact):
/// PD tracking of θ_d = θ_0 + 0.2 sin(2π f_i t) from rest, with a constant external torque `d`
/// acting against the motor from t = 0 (the plant receives τ − d), measurements exact. `visit`
/// is called at every sample k with (θ, θ̇, τ held over [t_{k−1}, t_k], θ̈).
inline constexpr int kSubsteps = 20;

template <typename Scalar, typename Visit>
void run_delta(const Vec3<Scalar>& d, int samples, Visit&& visit) {
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot;
  const Friction<Scalar> friction(no_friction<Scalar>());
  const Scalar dt = Scalar(1e-3);
  Plant<Scalar> plant(robot, friction, dt, kSubsteps);
  V3 theta0;
  ASSERT_EQ(robot.ik(V3(Scalar(0.02), Scalar(-0.01), Scalar(-0.42)), theta0), Status::kOk);
  ASSERT_EQ(plant.set_state(theta0, V3::Zero()), Status::kOk);
  PdController<Scalar> pd;
  V3 tau_prev = V3::Zero();
  for (int k = 0; k < samples; ++k) {
    if (k > 0) {
      ASSERT_EQ(plant.step(tau_prev - d), Status::kOk);
    }
    V3 ddtheta;
    KinematicsData<Scalar> kin;
    ASSERT_EQ(plant.acceleration(tau_prev - d, ddtheta, kin), Status::kOk);
    visit(k, plant.theta(), plant.dtheta(), tau_prev, ddtheta);
    const Scalar t = Scalar(k) * dt;
    const V3 freq(Scalar(1), Scalar(1.3), Scalar(0.7));
    const V3 theta_d =
        theta0 + Scalar(0.2) * (Scalar(2 * kPi) * t * freq).array().sin().matrix();
    V3 tau = V3::Zero();
    ASSERT_EQ(pd.step(theta_d - plant.theta(), tau), Status::kOk);
    V3 G;
    ASSERT_EQ(robot.gravity(plant.theta(), G), Status::kOk);
    tau_prev = tau + G;  // gravity feed-forward keeps the motion near θ_d
  }
}

template <typename Scalar>
class Observers : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(Observers, Scalars);

// ---- momentum observer --------------------------------------------------------------------

TYPED_TEST(Observers, MomentumResidualAnswersATorqueStepAsFirstOrderLag) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  const V3 d(Scalar(0.3), Scalar(-0.2), Scalar(0.25));
  MomentumObserverConfig<Scalar> config;
  config.gain = V3(Scalar(20), Scalar(50), Scalar(80));
  MomentumObserver<Scalar> observer(config, DeltaRobot<Scalar>(), Scalar(1e-3));
  const DeltaRobot<Scalar> robot;
  double worst_residual = 0, worst_zeta = 0;
  run_delta<Scalar>(d, 1000, [&](int k, const V3& theta, const V3& dtheta, const V3& tau,
                                 const V3& ddtheta) {
    ASSERT_EQ(observer.step(theta, dtheta, tau), Status::kOk);
    const double t = k * 1e-3;
    for (int i = 0; i < kJoints; ++i) {
      const double expected = double(d(i)) * (1 - std::exp(-double(config.gain(i)) * t));
      worst_residual = std::max(worst_residual,
                                std::abs(double(observer.residual()(i)) - expected) / 0.3);
    }
    if (k >= 900) {  // e^(−20·0.9) ≈ 1.5e-8: the lag has died out
      const V3 zeta = tau - robot.nominal_inertia() * ddtheta;  // the true ζ (eq. 2)
      worst_zeta = std::max(worst_zeta, double((observer.estimate() - zeta).cwiseAbs().maxCoeff()));
    }
  });
  EXPECT_LT(worst_residual, Tol<Scalar>::kResidual);
  EXPECT_LT(worst_zeta, Tol<Scalar>::kZeta);
}

TYPED_TEST(Observers, MomentumRejectsBadConfigurationAndInputsWithStateUnchanged) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  MomentumObserver<Scalar> observer;
  const DeltaRobot<Scalar> robot;
  V3 theta0;
  ASSERT_EQ(robot.ik(V3(Scalar(0), Scalar(0), Scalar(-0.4)), theta0), Status::kOk);
  ASSERT_EQ(observer.step(theta0, V3::Zero(), V3::Constant(Scalar(0.1))), Status::kOk);
  ASSERT_EQ(observer.step(theta0, V3::Constant(Scalar(0.01)), V3::Constant(Scalar(0.2))),
            Status::kOk);
  const MomentumObserver<Scalar> before = observer;

  MomentumObserverConfig<Scalar> bad;
  bad.gain(1) = Scalar(-1);
  const ConfigError e = bad.validate();
  EXPECT_EQ(e.status, Status::kInvalidConfig);
  EXPECT_STREQ(e.field, "gain");
  EXPECT_EQ(e.index, 1);
  EXPECT_EQ(e.value, -1.0);
  EXPECT_EQ(observer.configure(bad, robot, Scalar(1e-3)), Status::kInvalidConfig);
  EXPECT_EQ(observer.configure(MomentumObserverConfig<Scalar>(), robot, Scalar(0)),
            Status::kInvalidConfig);
  EXPECT_STREQ(MomentumObserver<Scalar>::validate(MomentumObserverConfig<Scalar>(), Scalar(0)).field,
               "dt");
  EXPECT_TRUE(same_state(observer, before));

  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(observer.step(V3(nan, 0, 0), V3::Zero(), V3::Zero()), Status::kNonFiniteInput);
  EXPECT_EQ(observer.step(theta0, V3::Zero(), V3(0, nan, 0)), Status::kNonFiniteInput);
  // A pose the kinematics reject: the observer passes the model's status on.
  const V3 bad_theta(Scalar(3.14), Scalar(0), Scalar(0));  // one arm folded back: no assembly
  KinematicsData<Scalar> kin;
  const Status model_status = robot.kinematics(bad_theta, V3::Zero(), kin);
  ASSERT_NE(model_status, Status::kOk);
  EXPECT_EQ(observer.step(bad_theta, V3::Zero(), V3::Zero()), model_status);
  EXPECT_TRUE(same_state(observer, before));
}

// The observer on the caller's model, fed the Delta's M, its Coriolis matrix C (DeltaRobot::
// coriolis) and G, equals the Delta's own observer, which forms C θ̇ and Cᵀθ̇ as (m_p + m_b) JᵀJ̇θ̇
// and (m_p + m_b) J̇ᵀJθ̇ without the matrix: a check of that Cᵀθ̇ against the matrix's transpose.
TYPED_TEST(Observers, MomentumOnTheCallersModelEqualsTheDeltasOwn) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;
  const DeltaRobot<Scalar> robot;
  MomentumObserverConfig<Scalar> config;
  config.gain = V3(Scalar(20), Scalar(50), Scalar(80));
  MomentumObserver<Scalar> delta(config, robot, Scalar(1e-3));
  MomentumObserverN<Scalar, kJoints> generic(config, robot.nominal_inertia(), Scalar(1e-3));
  double worst = 0, scale = 0;
  run_delta<Scalar>(V3(Scalar(0.3), Scalar(-0.2), Scalar(0.25)), 1000,
                    [&](int, const V3& theta, const V3& dtheta, const V3& tau, const V3&) {
                      M3 M, C;
                      V3 G;
                      ASSERT_EQ(robot.mass_matrix(theta, M), Status::kOk);
                      ASSERT_EQ(robot.coriolis(theta, dtheta, C), Status::kOk);
                      ASSERT_EQ(robot.gravity(theta, G), Status::kOk);
                      ASSERT_EQ(delta.step(theta, dtheta, tau), Status::kOk);
                      ASSERT_EQ(generic.step(dtheta, tau, M, C, G), Status::kOk);
                      worst = std::max(worst, double((delta.estimate() - generic.estimate())
                                                         .cwiseAbs()
                                                         .maxCoeff()));
                      worst = std::max(worst, double((delta.residual() - generic.residual())
                                                         .cwiseAbs()
                                                         .maxCoeff()));
                      scale = std::max(scale, double(delta.estimate().cwiseAbs().maxCoeff()));
                    });
  ASSERT_GT(scale, 0.1);
  EXPECT_LT(worst, scale * Tol<Scalar>::kSamePath);
}

// ---- ESO -------------------------------------------------------------------------------------

TYPED_TEST(Observers, EsoErrorPolesLieWhereTheBandwidthPutsThem) {
  using Scalar = TypeParam;
  EsoConfig<Scalar> config;
  config.bandwidth = Vec3<Scalar>(Scalar(30), Scalar(100), Scalar(400));
  const Scalar dt = Scalar(1e-3), inertia = Scalar(4e-3);
  const Eso<Scalar> eso(config, inertia, dt);
  // Φ of the exactly discretised Ī θ̈ + ζ = τ, written here independently of Eso::transition().
  Eigen::Matrix3d phi;
  const double t = double(dt), ib = double(inertia);
  phi << 1, t, -t * t / (2 * ib), 0, 1, -t / ib, 0, 0, 1;
  EXPECT_LT((eso.transition().template cast<double>() - phi).cwiseAbs().maxCoeff(),
            Tol<Scalar>::kPoly * 1e3);
  for (int i = 0; i < kJoints; ++i) {
    const Eigen::Vector3d l = eso.gain(i).template cast<double>();
    const Eigen::RowVector3d h(1, 0, 0);
    const Eigen::Matrix3d e = (Eigen::Matrix3d::Identity() - l * h) * phi;
    // det(zI − E) = z³ − c₂ z² + c₁ z − c₀ with c₂ = tr E, c₁ = Σ principal 2×2 minors, c₀ = det E.
    const double c2 = e.trace();
    const double c1 = e(0, 0) * e(1, 1) - e(0, 1) * e(1, 0) + e(0, 0) * e(2, 2) -
                      e(0, 2) * e(2, 0) + e(1, 1) * e(2, 2) - e(1, 2) * e(2, 1);
    const double c0 = e.determinant();
    const double beta = std::exp(-double(config.bandwidth(i)) * t);
    EXPECT_NEAR(c2, 3 * beta, Tol<Scalar>::kPoly * 3) << "joint " << i;
    EXPECT_NEAR(c1, 3 * beta * beta, Tol<Scalar>::kPoly * 3) << "joint " << i;
    EXPECT_NEAR(c0, beta * beta * beta, Tol<Scalar>::kPoly) << "joint " << i;
  }
}

TYPED_TEST(Observers, EsoErrorFollowsItsTriplePoleAndVanishesForConstantZeta) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  EsoConfig<Scalar> config;
  config.bandwidth = V3(Scalar(40), Scalar(100), Scalar(150));
  const double dt = 1e-3, inertia = 4e-3;
  Eso<Scalar> eso(config, Scalar(inertia), Scalar(dt));
  // The inertia plant Ī θ̈ + ζ = τ, integrated exactly in double (τ and ζ held over each
  // sample), starting with θ̇ = 0.5 rad/s and ζ = (0.3, −0.2, 0.1). The ESO starts at
  // [θ_m, 0, 0], so its initial error is e_0 = (0, −θ̇_0, −ζ) and e_k = E^k e_0: by
  // Cayley–Hamilton with det(zI − E) = (z − β)³, e_k − 3β e_{k−1} + 3β² e_{k−2} − β³ e_{k−3} = 0.
  Eigen::Vector3d theta(0.1, -0.2, 0.3), dtheta = Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3d zeta(0.3, -0.2, 0.1);
  Eigen::Vector3d tau_prev = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, 4> hist = Eigen::Matrix<double, 3, 4>::Zero();  // ζ errors k−3..k
  double worst = 0;
  for (int k = 0; k < 600; ++k) {
    if (k > 0) {
      const Eigen::Vector3d acc = (tau_prev - zeta) / inertia;
      theta += dt * dtheta + 0.5 * dt * dt * acc;
      dtheta += dt * acc;
    }
    ASSERT_EQ(eso.step(theta.cast<Scalar>(), tau_prev.cast<Scalar>()), Status::kOk);
    hist.leftCols<3>() = hist.rightCols<3>().eval();
    hist.col(3) = eso.estimate().template cast<double>() - zeta;
    if (k >= 3) {
      for (int i = 0; i < kJoints; ++i) {
        const double b = std::exp(-double(config.bandwidth(i)) * dt);
        const double rec =
            hist(i, 3) - 3 * b * hist(i, 2) + 3 * b * b * hist(i, 1) - b * b * b * hist(i, 0);
        worst = std::max(worst, std::abs(rec));
      }
    }
    tau_prev = Eigen::Vector3d(0.2 * std::sin(7.0 * k * dt), 0.1, -0.3 * std::cos(3.0 * k * dt));
  }
  EXPECT_LT(worst, Tol<Scalar>::kRecursion);
  // Zero steady-state error: after 0.6 s the slowest pole (ω_o = 40) has decayed by e^(−24).
  EXPECT_LT((eso.estimate().template cast<double>() - zeta).cwiseAbs().maxCoeff(),
            Tol<Scalar>::kZeta);
}

TYPED_TEST(Observers, EsoRejectsBadConfigurationAndInputsWithStateUnchanged) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  Eso<Scalar> eso;
  ASSERT_EQ(eso.step(V3::Constant(Scalar(0.1)), V3::Zero()), Status::kOk);
  ASSERT_EQ(eso.step(V3::Constant(Scalar(0.2)), V3::Constant(Scalar(0.3))), Status::kOk);
  const Eso<Scalar> before = eso;
  EsoConfig<Scalar> bad;
  bad.bandwidth(2) = std::numeric_limits<Scalar>::infinity();
  const ConfigError e = Eso<Scalar>::validate(bad, Scalar(1e-3), Scalar(1e-3));
  EXPECT_EQ(e.status, Status::kInvalidConfig);
  EXPECT_STREQ(e.field, "bandwidth");
  EXPECT_EQ(e.index, 2);
  EXPECT_EQ(eso.configure(bad, Scalar(1e-3), Scalar(1e-3)), Status::kInvalidConfig);
  EXPECT_STREQ(Eso<Scalar>::validate(EsoConfig<Scalar>(), Scalar(-1), Scalar(1e-3)).field, "inertia");
  EXPECT_EQ(eso.configure(EsoConfig<Scalar>(), Scalar(1e-3), Scalar(0)), Status::kInvalidConfig);
  EXPECT_TRUE(same_state(eso, before));
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(eso.step(V3(0, nan, 0), V3::Zero()), Status::kNonFiniteInput);
  EXPECT_EQ(eso.step(V3::Zero(), V3(0, 0, nan)), Status::kNonFiniteInput);
  EXPECT_TRUE(same_state(eso, before));
}

// ---- model-aided AKF ---------------------------------------------------------------------

TYPED_TEST(Observers, ModelAidedAkfRecoversAConstantExternalTorqueAtRest) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  // The robot held at rest by τ = G(θ₀) + d against a constant external torque d: θ̈ = 0, so
  // ζ = τ = G + d, of which the model predicts ζ_m = G + d − Ī M⁻¹ d; the AKF's random walk has
  // to find the constant remainder Ī M⁻¹ d.
  const DeltaRobot<Scalar> robot;
  V3 theta0, G;
  ASSERT_EQ(robot.ik(V3(Scalar(0.03), Scalar(0.02), Scalar(-0.4)), theta0), Status::kOk);
  ASSERT_EQ(robot.gravity(theta0, G), Status::kOk);
  const V3 d(Scalar(0.4), Scalar(-0.3), Scalar(0.2));
  const V3 tau = G + d;
  ModelAidedAkf<Scalar> filter(AkfConfig<Scalar>(), robot, Scalar(1e-3));
  const MeasVec<Scalar> z = measurement<Scalar>(theta0, V3::Zero());
  for (int k = 0; k < 5000; ++k) ASSERT_EQ(filter.step(z, tau), Status::kOk);
  EXPECT_LT(double((filter.estimate() - tau).cwiseAbs().maxCoeff()), Tol<Scalar>::kZeta * 100);
  Mat3<Scalar> M;
  ASSERT_EQ(robot.mass_matrix(theta0, M), Status::kOk);
  const V3 remainder = robot.nominal_inertia() * M.llt().solve(d);
  EXPECT_LT(double((filter.remainder() - remainder).cwiseAbs().maxCoeff()), Tol<Scalar>::kZeta * 100);
}

TYPED_TEST(Observers, ModelAidedAkfRejectsBadConfigurationAndInputsWithStateUnchanged) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  const DeltaRobot<Scalar> robot;
  const Friction<Scalar> friction;
  ModelAidedAkf<Scalar> filter(AkfConfig<Scalar>(), robot, Scalar(1e-3), &friction);
  V3 theta0;
  ASSERT_EQ(robot.ik(V3(Scalar(0), Scalar(0), Scalar(-0.4)), theta0), Status::kOk);
  const MeasVec<Scalar> z = measurement<Scalar>(theta0, V3::Constant(Scalar(0.1)));
  ASSERT_EQ(filter.step(z, V3::Constant(Scalar(0.2))), Status::kOk);
  ASSERT_EQ(filter.step(z, V3::Constant(Scalar(0.3))), Status::kOk);
  const auto same = [](const ModelAidedAkf<Scalar>& a, const ModelAidedAkf<Scalar>& b) {
    return same_bits(a.estimate(), b.estimate()) && same_bits(a.model_part(), b.model_part()) &&
           same_bits(a.akf().x(), b.akf().x()) && same_bits(a.akf().P(), b.akf().P()) &&
           same_bits(a.akf().q_diag(), b.akf().q_diag()) && a.has_friction() == b.has_friction();
  };
  const ModelAidedAkf<Scalar> before = filter;
  AkfConfig<Scalar> bad;
  bad.n_r = Scalar(1);
  EXPECT_STREQ(ModelAidedAkf<Scalar>::validate(bad, robot, Scalar(1e-3)).field, "n_r");
  EXPECT_EQ(filter.configure(bad, robot, Scalar(1e-3)), Status::kInvalidConfig);
  EXPECT_EQ(filter.configure(AkfConfig<Scalar>(), robot, Scalar(-1)), Status::kInvalidConfig);
  EXPECT_TRUE(same(filter, before));
  MeasVec<Scalar> nan_z = z;
  nan_z(4) = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(filter.step(nan_z, V3::Zero()), Status::kNonFiniteInput);
  EXPECT_TRUE(same(filter, before));
  // A finite torque whose model input u' = w (u − n), w = Ī M⁻¹, overflows is the model's
  // numerical failure, not a non-finite input (found by fuzz_model_aided_akf). Here w = 2 I,
  // restored as a state, and u = 0.75 of the largest number.
  ModelAidedAkf<Scalar> doubled = filter;
  typename ModelAidedAkf<Scalar>::State state = filter.state();
  state.w = Scalar(2) * Mat3<Scalar>::Identity();
  state.n.setZero();
  ASSERT_EQ(doubled.restore(state), Status::kOk);
  const ModelAidedAkf<Scalar> doubled_before = doubled;
  const V3 huge = V3::Constant(Scalar(0.75) * std::numeric_limits<Scalar>::max());
  EXPECT_EQ(doubled.step(z, huge), Status::kNumericalFailure);
  EXPECT_TRUE(same(doubled, doubled_before));
  // A first measurement at a pose the kinematics reject: with P(0) = 100 the posterior lands
  // next to it; the model's status is passed on and the filter stays as it was.
  ModelAidedAkf<Scalar> fresh(AkfConfig<Scalar>(), robot, Scalar(1e-3), &friction);
  const MeasVec<Scalar> far = measurement<Scalar>(V3(Scalar(3.14), Scalar(0), Scalar(0)), V3::Zero());
  Akf<Scalar> probe = fresh.akf();
  ASSERT_EQ(probe.step(far, V3::Zero()), Status::kOk);
  KinematicsData<Scalar> kin;
  const Status model_status = robot.kinematics(probe.x().template head<3>(),
                                               probe.x().template segment<3>(3), kin);
  ASSERT_NE(model_status, Status::kOk);
  const ModelAidedAkf<Scalar> fresh_before = fresh;
  EXPECT_EQ(fresh.step(far, V3::Zero()), model_status);
  EXPECT_TRUE(same(fresh, fresh_before));
}

// ---- checkpoints: state() and restore() -----------------------------------------------------

TYPED_TEST(Observers, RestoredStateContinuesBitForBitAndNonFiniteStateIsRefused) {
  using Scalar = TypeParam;
  using V3 = Vec3<Scalar>;
  const V3 d(Scalar(0.3), Scalar(-0.2), Scalar(0.25));
  const Friction<Scalar> friction;
  MomentumObserver<Scalar> mo, mo_copy;
  Eso<Scalar> eso, eso_copy;
  ModelAidedAkf<Scalar> maa(AkfConfig<Scalar>(), DeltaRobot<Scalar>(), Scalar(1e-3), &friction);
  ModelAidedAkf<Scalar> maa_copy(AkfConfig<Scalar>(), DeltaRobot<Scalar>(), Scalar(1e-3),
                                 &friction);
  int compared = 0;
  run_delta<Scalar>(d, 400, [&](int k, const V3& theta, const V3& dtheta, const V3& tau,
                                const V3&) {
    ASSERT_EQ(mo.step(theta, dtheta, tau), Status::kOk);
    ASSERT_EQ(eso.step(theta, tau), Status::kOk);
    ASSERT_EQ(maa.step(measurement<Scalar>(theta, dtheta), tau), Status::kOk);
    if (k == 200) {  // checkpoint into observers that never stepped
      ASSERT_EQ(mo_copy.restore(mo.state()), Status::kOk);
      ASSERT_EQ(eso_copy.restore(eso.state()), Status::kOk);
      ASSERT_EQ(maa_copy.restore(maa.state()), Status::kOk);
    } else if (k > 200) {
      ASSERT_EQ(mo_copy.step(theta, dtheta, tau), Status::kOk);
      ASSERT_EQ(eso_copy.step(theta, tau), Status::kOk);
      ASSERT_EQ(maa_copy.step(measurement<Scalar>(theta, dtheta), tau), Status::kOk);
      ASSERT_TRUE(same_bits(mo.estimate(), mo_copy.estimate())) << k;
      ASSERT_TRUE(same_bits(eso.estimate(), eso_copy.estimate())) << k;
      ASSERT_TRUE(same_bits(maa.estimate(), maa_copy.estimate())) << k;
      ++compared;
    }
  });
  EXPECT_EQ(compared, 199);
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  auto ms = mo.state();
  ms.beta(2) = nan;
  const MomentumObserver<Scalar> mo_before = mo;
  EXPECT_EQ(mo.restore(ms), Status::kNonFiniteInput);
  EXPECT_TRUE(same_state(mo, mo_before));
  auto es = eso.state();
  es.dtheta(0) = nan;
  const Eso<Scalar> eso_before = eso;
  EXPECT_EQ(eso.restore(es), Status::kNonFiniteInput);
  EXPECT_TRUE(same_state(eso, eso_before));
  auto fs = maa.state();
  fs.akf.x(8) += Scalar(1);
  fs.w(1, 1) = nan;  // outside the inner AKF: refused before the AKF is touched
  const V3 estimate = maa.estimate(), remainder = maa.remainder();
  EXPECT_EQ(maa.restore(fs), Status::kNonFiniteInput);
  EXPECT_TRUE(same_bits(maa.estimate(), estimate));
  EXPECT_TRUE(same_bits(maa.remainder(), remainder));
}

}  // namespace
