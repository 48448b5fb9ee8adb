// test_model.cpp — facts about the robot model that need no reference implementation, for double
// and float: kinematic round trips, finite-difference derivatives, M symmetric positive definite,
// the gravity balance, and the statuses of bad inputs.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <limits>
#include <random>
#include <string>

#include "deltaest/format.hpp"
#include "deltaest/model/delta_robot.hpp"

namespace deltaest {
namespace {

template <typename Scalar>
class ModelTest : public ::testing::Test {
 protected:
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;
  DeltaRobot<Scalar> robot;
  std::mt19937 rng{12345};

  /// A random reachable pose in the working space |p_xy| ≤ 0.15 m, −0.5 ≤ p_z ≤ −0.3 m.
  V3 random_pose() {
    std::uniform_real_distribution<double> uxy(-0.15, 0.15), uz(-0.5, -0.3);
    for (;;) {
      const V3 p(Scalar(uxy(rng)), Scalar(uxy(rng)), Scalar(uz(rng)));
      V3 theta;
      if (p.template head<2>().norm() <= Scalar(0.15) && robot.ik(p, theta) == Status::kOk) return p;
    }
  }
  /// Joint angles on a serial singularity (a leg stretched: arm and forearm aligned), to
  /// rounding; the first angles found at which jacobian() reports kSingular. The IK of the last
  /// reachable pose of a bisection in x is not enough: at the workspace edge the IK has a
  /// square-root branch point, so its angles lie up to ~√ε off the singular manifold (3e-4 rad
  /// in float), above the threshold ε_s·|a_i|·La of docs/conventions.md (ε_s = 1e-5 in float).
  /// In joint space the manifold is a simple root of det J = det A⁻¹ · b₁b₂b₃ (b_i changes sign
  /// as arm i swings through the aligned position), so a bisection of one joint angle on the
  /// sign of det J then reaches it to rounding.
  V3 serial_singular_angles() const {
    Scalar lo = 0, hi = Scalar(0.5);
    V3 theta;
    for (int k = 0; k < 200; ++k) {
      const Scalar mid = (lo + hi) / 2;
      (robot.ik(V3(mid, 0, Scalar(-0.4)), theta) == Status::kOk ? lo : hi) = mid;
    }
    EXPECT_EQ(robot.ik(V3(lo, 0, Scalar(-0.4)), theta), Status::kOk);
    M3 J;
    if (robot.jacobian(theta, J) == Status::kSingular) return theta;
    const bool positive = J.determinant() > 0;
    for (int i = 0; i < kJoints; ++i) {
      for (const Scalar dir : {Scalar(1), Scalar(-1)}) {
        for (Scalar step = Scalar(1e-9); step < Scalar(0.1); step *= 2) {
          V3 far = theta;
          far(i) += dir * step;
          const Status s = robot.jacobian(far, J);
          if (s == Status::kSingular) return far;
          if (s != Status::kOk || (J.determinant() > 0) == positive) continue;
          V3 near = theta;  // det J keeps the sign of `positive` at `near`, flips at `far`
          for (int k = 0; k < 200; ++k) {
            V3 mid = near;
            mid(i) = (near(i) + far(i)) / 2;
            const Status sm = robot.jacobian(mid, J);
            if (sm == Status::kSingular) return mid;
            if (sm != Status::kOk) break;
            ((J.determinant() > 0) == positive ? near : far) = mid;
          }
        }
      }
    }
    ADD_FAILURE() << "det J changes sign near the workspace edge, but jacobian() never reports "
                     "kSingular there";
    return theta;
  }
  // Tolerances: double keeps ~1e-12 on round trips; float has 24-bit mantissas, and the
  // kinematics chains ~10 operations on O(0.1–1) values, so 1e-4 rad / 1e-5 m.
  static constexpr Scalar kRoundTrip = std::is_same_v<Scalar, double> ? Scalar(1e-12) : Scalar(2e-4);
  static constexpr Scalar kFd = std::is_same_v<Scalar, double> ? Scalar(1e-7) : Scalar(5e-2);
  static constexpr Scalar kFdStep = std::is_same_v<Scalar, double> ? Scalar(1e-6) : Scalar(1e-2);
};

using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(ModelTest, Scalars);

TYPED_TEST(ModelTest, FkOfIkIsIdentity) {
  using V3 = Vec3<TypeParam>;
  for (int n = 0; n < 300; ++n) {
    const V3 p = this->random_pose();
    V3 theta, back;
    ASSERT_EQ(this->robot.ik(p, theta), Status::kOk);
    ASSERT_EQ(this->robot.fk(theta, back), Status::kOk);
    EXPECT_LT((back - p).norm(), this->kRoundTrip) << p.transpose();
    ASSERT_EQ(this->robot.ik(back, theta), Status::kOk);
    V3 theta2;
    ASSERT_EQ(this->robot.ik(p, theta2), Status::kOk);
    EXPECT_LT((theta - theta2).norm(), this->kRoundTrip * 10);
  }
}

TYPED_TEST(ModelTest, ConstraintsHoldAtFk) {
  using V3 = Vec3<TypeParam>;
  const auto& q = this->robot.params();
  for (int n = 0; n < 100; ++n) {
    V3 theta;
    ASSERT_EQ(this->robot.ik(this->random_pose(), theta), Status::kOk);
    V3 p;
    ASSERT_EQ(this->robot.fk(theta, p), Status::kOk);
    for (int i = 0; i < kJoints; ++i) {
      const V3 u = this->robot.chain_axis(i);
      const V3 elbow = q.f * u + q.la * (std::cos(theta(i)) * u - std::sin(theta(i)) * V3::UnitZ());
      EXPECT_NEAR((elbow - (p + q.r * u)).norm(), q.lb, this->kRoundTrip * 10);
    }
    EXPECT_LT(p.z(), TypeParam(0));
  }
}

TYPED_TEST(ModelTest, JacobianMatchesCentralDifferences) {
  using V3 = Vec3<TypeParam>;
  using M3 = Mat3<TypeParam>;
  const TypeParam h = this->kFdStep;
  for (int n = 0; n < 50; ++n) {
    V3 theta;
    ASSERT_EQ(this->robot.ik(this->random_pose(), theta), Status::kOk);
    M3 J, fd;
    ASSERT_EQ(this->robot.jacobian(theta, J), Status::kOk);
    for (int j = 0; j < kJoints; ++j) {
      V3 pp, pm;
      ASSERT_EQ(this->robot.fk(theta + h * V3::Unit(j), pp), Status::kOk);
      ASSERT_EQ(this->robot.fk(theta - h * V3::Unit(j), pm), Status::kOk);
      fd.col(j) = (pp - pm) / (2 * h);
    }
    EXPECT_LT((J - fd).norm(), this->kFd * J.norm());
  }
}

TYPED_TEST(ModelTest, JacobianDotMatchesDifferencesAlongAMotion) {
  using V3 = Vec3<TypeParam>;
  using M3 = Mat3<TypeParam>;
  const TypeParam h = this->kFdStep;
  std::uniform_real_distribution<double> uv(-2.0, 2.0);
  for (int n = 0; n < 50; ++n) {
    V3 theta;
    ASSERT_EQ(this->robot.ik(this->random_pose(), theta), Status::kOk);
    const V3 dtheta(TypeParam(uv(this->rng)), TypeParam(uv(this->rng)), TypeParam(uv(this->rng)));
    M3 Jd, Jp, Jm;
    ASSERT_EQ(this->robot.jacobian_dot(theta, dtheta, Jd), Status::kOk);
    ASSERT_EQ(this->robot.jacobian(theta + h * dtheta, Jp), Status::kOk);
    ASSERT_EQ(this->robot.jacobian(theta - h * dtheta, Jm), Status::kOk);
    const M3 fd = (Jp - Jm) / (2 * h);
    EXPECT_LT((Jd - fd).norm(), this->kFd * (Jd.norm() + TypeParam(1e-3)));
  }
}

TYPED_TEST(ModelTest, MassMatrixIsSymmetricPositiveDefinite) {
  using V3 = Vec3<TypeParam>;
  using M3 = Mat3<TypeParam>;
  for (int n = 0; n < 100; ++n) {
    V3 theta;
    ASSERT_EQ(this->robot.ik(this->random_pose(), theta), Status::kOk);
    M3 M;
    ASSERT_EQ(this->robot.mass_matrix(theta, M), Status::kOk);
    EXPECT_LT((M - M.transpose()).norm(), std::numeric_limits<TypeParam>::epsilon() * M.norm());
    const Eigen::SelfAdjointEigenSolver<M3> eig(M);
    // M ≥ Ī I₃ because (m_p + m_b) JᵀJ is positive semidefinite.
    EXPECT_GE(eig.eigenvalues().minCoeff(),
              this->robot.nominal_inertia() * (1 - 100 * std::numeric_limits<TypeParam>::epsilon()));
  }
}

TYPED_TEST(ModelTest, GravityTorqueHoldsTheRobotAtRest) {
  using V3 = Vec3<TypeParam>;
  for (int n = 0; n < 100; ++n) {
    V3 theta, G, dd;
    ASSERT_EQ(this->robot.ik(this->random_pose(), theta), Status::kOk);
    ASSERT_EQ(this->robot.gravity(theta, G), Status::kOk);
    ASSERT_EQ(this->robot.forward_dynamics(theta, V3::Zero(), G, dd), Status::kOk);
    EXPECT_LT(dd.norm(), this->kRoundTrip * 1e3);
    // Without the holding torque the robot falls: the model is not trivially zero.
    ASSERT_EQ(this->robot.forward_dynamics(theta, V3::Zero(), V3::Zero(), dd), Status::kOk);
    EXPECT_GT(dd.norm(), TypeParam(1));
  }
}

TYPED_TEST(ModelTest, BadInputsReturnStatusAndLeaveOutputs) {
  using V3 = Vec3<TypeParam>;
  using M3 = Mat3<TypeParam>;
  const TypeParam nan = std::numeric_limits<TypeParam>::quiet_NaN();
  V3 out = V3::Constant(TypeParam(7));
  EXPECT_EQ(this->robot.ik(V3(0, 0, TypeParam(0.1)), out), Status::kUnreachable);
  EXPECT_EQ(this->robot.ik(V3(TypeParam(0.5), 0, TypeParam(-0.3)), out), Status::kUnreachable);
  EXPECT_EQ(this->robot.ik(V3(0, nan, TypeParam(-0.4)), out), Status::kNonFiniteInput);
  EXPECT_EQ(this->robot.fk(V3(0, nan, 0), out), Status::kNonFiniteInput);
  EXPECT_EQ(out, V3::Constant(TypeParam(7)));
  // Sphere centres nearly collinear: the three forearms cannot meet in one point.
  EXPECT_EQ(this->robot.fk(V3(0, 0, TypeParam(3.0)), out), Status::kUnreachable);
  // They meet, but only above the base: not the working branch.
  EXPECT_EQ(this->robot.fk(V3(0, 0, TypeParam(2.8)), out), Status::kUnreachable);
  EXPECT_EQ(out, V3::Constant(TypeParam(7)));
  // Serial singularity: on the workspace boundary arm and forearm are aligned.
  M3 J = M3::Constant(TypeParam(3));
  EXPECT_EQ(this->robot.jacobian(this->serial_singular_angles(), J), Status::kSingular);
  EXPECT_EQ(J, M3::Constant(TypeParam(3)));
}

TEST(ModelParams, ValidationNamesTheBadValue) {
  DeltaParams<double> p;
  EXPECT_TRUE(p.validate().ok());
  p.lb = -1;
  EXPECT_EQ(describe(p.validate()), "lb must be finite and positive, got -1");
  EXPECT_THROW(DeltaRobot<double>{p}, ConfigException);
  DeltaParams<double> q;
  q.r = 0.2;  // f = 0.1 < r
  EXPECT_EQ(q.validate().status, Status::kInvalidConfig);
  EXPECT_STREQ(q.validate().field, "f");
  EXPECT_EQ(q.validate().value, 0.1);
  DeltaParams<double> arms;
  arms.la = 0.5;  // lb = 0.435 < la: no working branch
  EXPECT_STREQ(arms.validate().field, "lb");
  FrictionParams<double> f;
  f.gamma5(1) = -2;
  EXPECT_EQ(describe(f.validate()), "gamma5[1] must be finite and non-negative, got -2");
  EXPECT_THROW(Friction<double>{f}, ConfigException);
}

TEST(ModelParams, ConfigureLeavesTheModelUnchangedOnFailure) {
  DeltaRobot<double> robot;
  const double inertia = robot.nominal_inertia();
  DeltaParams<double> bad;
  bad.ma = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(robot.configure(bad), Status::kInvalidConfig);
  EXPECT_EQ(robot.nominal_inertia(), inertia);
  EXPECT_EQ(robot.params().ma, DeltaParams<double>().ma);
  DeltaParams<double> heavier;
  heavier.ma = 0.4;
  ASSERT_EQ(robot.configure(heavier), Status::kOk);
  EXPECT_EQ(robot.nominal_inertia(), DeltaRobot<double>(heavier).nominal_inertia());
  EXPECT_GT(robot.nominal_inertia(), inertia);
  Friction<double> friction;
  FrictionParams<double> fbad;
  fbad.gamma1(0) = -1;
  EXPECT_EQ(friction.configure(fbad), Status::kInvalidConfig);
  EXPECT_EQ(friction.params().gamma1, FrictionParams<double>().gamma1);
}

}  // namespace
}  // namespace deltaest
