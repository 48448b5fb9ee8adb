// test_faults.cpp — the fault injector (faults.hpp) and ControlLoop's fault policy
// (docs/realtime.md, "Faults"), for double and float: a missing sample makes the AKF predict
// only (bit for bit Akf::predict) and the LFDM and AMB hold; the compensation fades out over
// fade_samples and back in; the controller's torque limit clips what it outputs and what the
// estimators see; a numerically failing estimator is marked failed from the right sample and the
// loop goes on; the injector draws its own stream and changes nothing when every fault is off.
// (No-allocation and noexcept of the faulty path are tested in test_realtime.cpp.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "deltaest/control/control_loop.hpp"
#include "deltaest/format.hpp"
#include "deltaest/simulation/faults.hpp"
#include "deltaest/simulation/simulator.hpp"

namespace {

using namespace deltaest;

template <typename S>
class FaultTest : public ::testing::Test {
 protected:
  using V3 = Vec3<S>;
  static constexpr S kT = S(1e-3);
  const DeltaRobot<S> robot;

  /// A plausible sample k of a slow motion near the home pose (finite everywhere).
  static ControlInput<S> sample(int k) {
    ControlInput<S> in;
    const S t = S(k) * kT;
    in.theta = V3(S(0.1) * std::sin(t), S(0.05) * std::cos(t), S(-0.02) * t);
    in.dtheta = V3(S(0.1) * std::cos(t), S(-0.05) * std::sin(t), S(-0.02));
    in.accel = V3(S(0.01), S(-0.02), S(0.03));
    in.theta_d = in.theta + V3::Constant(S(0.01));
    return in;
  }
  static bool same(const V3& a, const V3& b) {
    return std::memcmp(a.data(), b.data(), sizeof(S) * 3) == 0;
  }
};

using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(FaultTest, Scalars);

TYPED_TEST(FaultTest, MissingSampleMakesTheAkfPredictOnlyAndTheOthersHold) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  ControlLoopConfig<S> c;
  c.compensation = Compensation::kAkf;
  ControlLoop<S> loop(this->robot, this->kT, c);
  V3 tau;
  for (int k = 0; k < 20; ++k) ASSERT_EQ(loop.step(this->sample(k), tau), Status::kOk);
  Akf<S> akf = loop.akf();  // the filter as it is, to be predicted alone
  const V3 lfdm = loop.lfdm_estimate(), amb = loop.amb_estimate(), applied = loop.applied_torque();
  const StateVec<S> q = loop.akf().q_diag();
  const MeasVec<S> r = loop.akf().r_diag(), e_bar = loop.akf().e_bar();

  ControlInput<S> in = this->sample(20);
  in.valid = false;  // e.g. a bus timeout: whatever the channels hold is ignored
  ASSERT_EQ(loop.step(in, tau), Status::kOk);
  ASSERT_EQ(akf.predict(applied), Status::kOk);
  EXPECT_EQ(loop.akf().x(), akf.x());
  EXPECT_EQ(loop.akf().P(), akf.P());
  EXPECT_EQ(loop.akf().q_diag(), q);  // the adaptive windows ingested nothing
  EXPECT_EQ(loop.akf().r_diag(), r);
  EXPECT_EQ(loop.akf().e_bar(), e_bar);
  EXPECT_TRUE(this->same(loop.lfdm_estimate(), lfdm));
  EXPECT_TRUE(this->same(loop.amb_estimate(), amb));
  for (const Estimator e : {Estimator::kAkf, Estimator::kLfdm, Estimator::kAmb}) {
    EXPECT_EQ(loop.health(e), Health::kHeld) << to_string(e);
  }
  EXPECT_TRUE(tau.allFinite());
  EXPECT_EQ(loop.compensation_weight(), S(c.fade_samples - 1) / S(c.fade_samples));

  // A NaN accelerometer only: the AMB holds, the AKF and the LFDM take the sample.
  in = this->sample(21);
  in.accel(1) = std::numeric_limits<S>::quiet_NaN();
  ASSERT_EQ(loop.step(in, tau), Status::kOk);
  EXPECT_EQ(loop.health(Estimator::kAkf), Health::kFresh);
  EXPECT_EQ(loop.health(Estimator::kLfdm), Health::kFresh);
  EXPECT_EQ(loop.health(Estimator::kAmb), Health::kHeld);
  EXPECT_EQ(loop.compensation_weight(), S(1));  // back in with the fresh AKF sample
  // A NaN angle: the AKF predicts, the LFDM (θ̇ only) takes the sample, the AMB holds.
  in = this->sample(22);
  in.theta(2) = std::numeric_limits<S>::infinity();
  ASSERT_EQ(loop.step(in, tau), Status::kOk);
  EXPECT_EQ(loop.health(Estimator::kAkf), Health::kHeld);
  EXPECT_EQ(loop.health(Estimator::kLfdm), Health::kFresh);
  EXPECT_EQ(loop.health(Estimator::kAmb), Health::kHeld);
  EXPECT_TRUE(tau.allFinite());
}

TYPED_TEST(FaultTest, PdUsesThePredictedAngleOfAMissingChannel) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  ControlLoopConfig<S> c;  // PD alone: τ = PD(θ_d − θ)
  ControlLoop<S> loop(this->robot, this->kT, c);
  PdController<S> pd(c.pd, this->kT);
  V3 tau, tau_pd;
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(loop.step(this->sample(k), tau), Status::kOk);
    ASSERT_EQ(pd.step(this->sample(k).theta_d - this->sample(k).theta, tau_pd), Status::kOk);
  }
  ControlInput<S> in = this->sample(10);
  const V3 measured = in.theta;
  in.theta(0) = std::numeric_limits<S>::quiet_NaN();
  ASSERT_EQ(loop.step(in, tau), Status::kOk);
  V3 used = measured;
  used(0) = loop.akf().x()(0);  // the AKF's prediction for the missing channel
  ASSERT_EQ(pd.step(in.theta_d - used, tau_pd), Status::kOk);
  EXPECT_TRUE(this->same(tau, tau_pd));
  EXPECT_NE(used(0), measured(0));
}

TYPED_TEST(FaultTest, CompensationFadesOutAndBackInLinearly) {
  using S = TypeParam;
  ControlLoopConfig<S> c;
  c.compensation = Compensation::kLfdm;
  c.fade_samples = 4;
  ControlLoop<S> loop(this->robot, this->kT, c);
  Vec3<S> tau;
  const S expected[] = {1, 0.75, 0.5, 0.25, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1};
  for (int k = 0; k < 12; ++k) {
    ControlInput<S> in = this->sample(k);
    if (k >= 1 && k <= 6) in.dtheta(1) = std::numeric_limits<S>::quiet_NaN();  // the LFDM's input
    ASSERT_EQ(loop.step(in, tau), Status::kOk);
    EXPECT_EQ(loop.compensation_weight(), expected[k]) << "sample " << k;
    EXPECT_TRUE(tau.allFinite());
  }
  c.fade_samples = 0;
  EXPECT_EQ(describe(ControlLoop<S>::validate(this->kT, c)),
            "controller.fade_samples must be an integer of at least 1, got 0");
}

TYPED_TEST(FaultTest, TorqueLimitClipsTheOutputAndWhatTheEstimatorsSee) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  ControlLoopConfig<S> c;
  c.compensation = Compensation::kAkf;
  c.torque_limit = V3(S(0.05), S(0), std::numeric_limits<S>::infinity());  // joint 1, 2: none
  ControlLoop<S> loop(this->robot, this->kT, c);
  Lfdm<S> lfdm(c.lfdm, this->robot.nominal_inertia(), this->kT);
  V3 tau, tau_prev = V3::Zero();
  int clipped = 0;
  for (int k = 0; k < 200; ++k) {
    ControlInput<S> in = this->sample(k);
    in.theta_d(0) += S(0.1) * S(k % 3);  // jumps that need more than 0.05 N·m
    ASSERT_EQ(loop.step(in, tau), Status::kOk);
    EXPECT_LE(std::abs(tau(0)), S(0.05));
    clipped += std::abs(tau(0)) == S(0.05);
    EXPECT_TRUE(this->same(loop.applied_torque(), tau));
    // The estimators saw the clipped torque: an LFDM fed it matches the loop's, bit for bit.
    ASSERT_EQ(lfdm.step(in.dtheta, tau_prev), Status::kOk);
    EXPECT_TRUE(this->same(lfdm.estimate(), loop.lfdm_estimate())) << "sample " << k;
    tau_prev = tau;
  }
  EXPECT_GT(clipped, 50);
  c.torque_limit(1) = -1;
  EXPECT_EQ(describe(ControlLoop<S>::validate(this->kT, c)),
            "controller.torque_limit[1] must be non-negative (0 or inf = none), got -1");
}

TYPED_TEST(FaultTest, NumericalFailureMarksTheEstimatorFailedAndTheLoopGoesOn) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  ControlLoopConfig<S> c;
  c.compensation = Compensation::kAkf;
  c.fade_samples = 10;
  // ζ̂₁(0) so large that joint 1's θ̇ innovation grows by (T/Ī) ζ̂₁(0) per sample until
  // (e − ē)(e − ē)ᵀ of eq. 14 overflows, a few samples in (docs/realtime.md, "Faults"). The
  // torque limit keeps the compensation of that ζ̂ from cancelling it in the AKF's own input.
  c.akf.x0(2 * kJoints) = std::sqrt(std::numeric_limits<S>::max()) / S(2.1);
  c.torque_limit = V3::Constant(S(5));
  ControlLoop<S> loop(this->robot, this->kT, c);
  // The same filter alone tells at which sample it first fails.
  Akf<S> alone(c.akf, this->robot.nominal_inertia(), this->kT);
  int first_failure = -1;
  V3 tau;
  for (int k = 0; k < 300; ++k) {
    const ControlInput<S> in = this->sample(k);
    if (first_failure < 0) {
      MeasVec<S> z;
      z << in.theta, in.dtheta;
      if (alone.step(z, loop.applied_torque()) != Status::kOk) first_failure = k;
    }
    ASSERT_EQ(loop.step(in, tau), Status::kOk) << "sample " << k;
    EXPECT_TRUE(tau.allFinite());
    const bool failed = first_failure >= 0;
    EXPECT_EQ(loop.health(Estimator::kAkf), failed ? Health::kFailed : Health::kFresh) << k;
    EXPECT_EQ(loop.health(Estimator::kLfdm), Health::kFresh);
    EXPECT_EQ(loop.health(Estimator::kAmb), Health::kFresh);
    if (failed && k >= first_failure + c.fade_samples) {
      EXPECT_EQ(loop.compensation_weight(), S(0)) << k;  // PD alone from here on
    }
  }
  ASSERT_GT(first_failure, 0) << "the overflowing innovation must make the filter fail";
  EXPECT_EQ(loop.failure(Estimator::kAkf), Status::kNumericalFailure);
  EXPECT_EQ(loop.failed_at(Estimator::kAkf), first_failure);
  EXPECT_EQ(loop.failed_at(Estimator::kLfdm), -1);
  EXPECT_EQ(loop.failure(Estimator::kLfdm), Status::kOk);
  // The frozen estimate is the last good one, and finite.
  EXPECT_TRUE(loop.akf_estimate().allFinite());
  EXPECT_TRUE(loop.lfdm_estimate().allFinite() && loop.amb_estimate().allFinite());
  loop.reset();
  EXPECT_EQ(loop.health(Estimator::kAkf), Health::kFresh);
  EXPECT_EQ(loop.failed_at(Estimator::kAkf), -1);
}

TYPED_TEST(FaultTest, BadReferenceLeavesEverythingUnchanged) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  ControlLoop<S> loop(this->robot, this->kT, ControlLoopConfig<S>());
  V3 tau;
  ASSERT_EQ(loop.step(this->sample(0), tau), Status::kOk);
  const V3 before = tau;
  const StateVec<S> x = loop.akf().x();
  ControlInput<S> in = this->sample(1);
  in.theta_d(0) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(loop.step(in, tau), Status::kNonFiniteInput);
  EXPECT_STREQ(loop.failed_stage(), "PD controller");
  EXPECT_TRUE(this->same(tau, before));
  EXPECT_EQ(loop.akf().x(), x);
  EXPECT_EQ(loop.samples(), 1);
}

TYPED_TEST(FaultTest, InjectorOffChangesNothingAndDrawsItsOwnStream) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  FaultConfig<S> off;
  EXPECT_FALSE(off.any());
  EXPECT_TRUE(off.validate().ok());
  FaultInjector<S> inj(off, 1);
  for (int k = 0; k < 1000; ++k) {
    ControlInput<S> in = this->sample(k);
    const ControlInput<S> before = in;
    inj.apply(S(k) * this->kT, in);
    ASSERT_TRUE(in.valid);
    ASSERT_TRUE(this->same(in.theta, before.theta) && this->same(in.dtheta, before.dtheta) &&
                this->same(in.accel, before.accel));
    const V3 tau(S(1e3), S(-1e3), S(0.5));
    ASSERT_TRUE(this->same(inj.saturate(tau), tau));
  }
  // The stream: seed + kFaultSeedOffset, kFaultDrawsPerSample uniforms per sample, u < p.
  FaultConfig<S> on;
  on.dropout_prob = S(0.25);
  FaultInjector<S> drop(on, 42);
  SplitMix64 rng(42 + kFaultSeedOffset);
  int dropped = 0;
  for (int k = 0; k < 2000; ++k) {
    double u[kFaultDrawsPerSample];
    for (double& x : u) x = rng.uniform();
    ControlInput<S> in = this->sample(k);
    drop.apply(S(k) * this->kT, in);
    ASSERT_EQ(!in.valid, u[0] < double(S(0.25))) << k;
    dropped += !in.valid;
    if (!in.valid) {
      ASSERT_FALSE(in.theta.allFinite() || in.dtheta.allFinite());
    }
  }
  EXPECT_EQ(drop.counts().dropped, dropped);
  EXPECT_NEAR(dropped / 2000.0, 0.25, 0.03);  // 3.1 standard deviations
}

TYPED_TEST(FaultTest, StuckEncoderFreezesAtTheLastReadingBeforeItsStart) {
  using S = TypeParam;
  FaultConfig<S> c;
  c.stuck_encoder = {1, S(0.010), S(0.020)};
  FaultInjector<S> inj(c, 3);
  S last_before = 0;
  for (int k = 0; k < 30; ++k) {
    const S t = S(k) * this->kT;
    ControlInput<S> in = this->sample(k);
    const ControlInput<S> sensor = in;
    inj.apply(t, in);
    if (t < c.stuck_encoder.start) last_before = sensor.theta(1);
    const bool stuck = t >= c.stuck_encoder.start && t < c.stuck_encoder.stop;
    EXPECT_EQ(in.theta(1), stuck ? last_before : sensor.theta(1)) << k;
    EXPECT_EQ(in.theta(0), sensor.theta(0));
    EXPECT_EQ(in.dtheta(1), sensor.dtheta(1));  // only the angle reading freezes
  }
  EXPECT_EQ(inj.counts().stuck, 10);
}

TYPED_TEST(FaultTest, FaultConfigNamesTheBadField) {
  using S = TypeParam;
  const auto error = [](auto edit) {
    SimulationConfig<S> c;
    edit(c.faults);
    return describe(c.validate());
  };
  EXPECT_EQ(error([](FaultConfig<S>& f) { f.dropout_prob = S(1.5); }),
            "faults.dropout_prob must be a probability in [0, 1], got 1.5");
  EXPECT_EQ(error([](FaultConfig<S>& f) { f.nan_prob = std::numeric_limits<S>::quiet_NaN(); }),
            "faults.nan_prob must be a probability in [0, 1], got nan");
  EXPECT_EQ(error([](FaultConfig<S>& f) { f.stuck_encoder.joint = 3; }),
            "faults.stuck_encoder[0] must be a joint 0, 1, 2, or -1 for none, got 3");
  EXPECT_EQ(error([](FaultConfig<S>& f) { f.stuck_encoder = {0, S(2), S(1)}; }),
            "faults.stuck_encoder[2] must be finite and at least the start, got 1");
  EXPECT_EQ(error([](FaultConfig<S>& f) { f.torque_limit(2) = S(-1); }),
            "faults.torque_limit[2] must be non-negative (0 or inf = none), got -1");
}

/// The simulator with 5 % dropped samples and 1 % NaN channels over the paper's 10 s: a finite
/// torque at every sample, and AKF compensation still beats PD alone on every joint.
TEST(FaultSimulation, PaperRunWithDropoutsAndNanChannels) {
  SimulationConfig<double> c;
  c.faults.dropout_prob = 0.05;
  c.faults.nan_prob = 0.01;
  c.plant.substeps = 20;  // the fault policy, not the integrator, is under test
  SimulationConfig<double> akf = c;
  akf.control.compensation = Compensation::kAkf;
  const SimulationResult pd_run = simulate(c), akf_run = simulate(akf);
  ASSERT_EQ(akf_run.t.size(), 10000);
  EXPECT_TRUE(akf_run.tau.allFinite() && pd_run.tau.allFinite());
  EXPECT_NEAR(akf_run.faults.dropped / 10000.0, 0.05, 0.01);
  for (int j = 0; j < 3; ++j) {
    const auto rms = [j](const SimulationResult& r) {
      return std::sqrt((r.theta_d.col(j) - r.theta.col(j)).squaredNorm() / double(r.t.size()));
    };
    EXPECT_LT(rms(akf_run), rms(pd_run)) << "joint " << j;
  }
  // Held samples: every dropped sample holds all three estimators; the baselines are off.
  for (int i = 0; i < kPaperEstimators; ++i) {
    EXPECT_GE((akf_run.health.col(i).array() == std::int8_t(Health::kHeld)).count(),
              akf_run.faults.dropped);
    EXPECT_EQ(akf_run.failures[std::size_t(i)].sample, -1);
  }
  for (int i = kPaperEstimators; i < kEstimators; ++i) {
    EXPECT_TRUE((akf_run.health.col(i).array() == std::int8_t(Health::kOff)).all());
  }
  EXPECT_EQ(akf_run.zeta_hat_momentum.rows(), 0);
}

TEST(FaultSimulation, FailingAkfIsRecordedAndTheRunFinishes) {
  SimulationConfig<double> c;
  c.duration = 0.5;
  c.plant.substeps = 4;
  c.control.akf.x0(2 * kJoints) = 4e153;  // the innovation's square overflows (eq. 14)
  const SimulationResult r = simulate(c);  // today's abort is gone
  ASSERT_EQ(r.t.size(), 500);
  const auto& f = r.failures[0];
  ASSERT_GE(f.sample, 0);
  EXPECT_EQ(f.status, Status::kNumericalFailure);
  EXPECT_GT(f.sample, 0);
  EXPECT_EQ(f.reason, to_string(Status::kNumericalFailure)) << f.reason;
  for (Eigen::Index k = 0; k < r.t.size(); ++k) {
    EXPECT_EQ(r.health(k, 0), std::int8_t(k < f.sample ? Health::kFresh : Health::kFailed)) << k;
  }
  // PD alone does not depend on the AKF: the LFDM and AMB results equal those of a run whose
  // AKF does not fail, bit for bit.
  SimulationConfig<double> healthy = c;
  healthy.control.akf = AkfConfig<double>();
  const SimulationResult h = simulate(healthy);
  EXPECT_EQ(r.zeta_hat_lfdm, h.zeta_hat_lfdm);
  EXPECT_EQ(r.zeta_hat_amb, h.zeta_hat_amb);
  EXPECT_EQ(r.tau, h.tau);
  EXPECT_EQ(r.failures[1].sample, -1);
  EXPECT_EQ(r.failures[2].sample, -1);
}

}  // namespace

namespace {

using namespace deltaest;

// The baselines in the loop (docs/simulation.md, "Compensation"): each steps bit for bit as the
// estimator alone on the same inputs and applied torque; a missing sample makes the ESO and the
// model-aided AKF predict only and the momentum observer hold and restart its difference; a
// baseline that is neither named in `observers` nor compensating is off.
TYPED_TEST(FaultTest, BaselinesStepAsAloneAndFollowTheFaultPolicy) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  ControlLoopConfig<S> c;
  c.compensation = Compensation::kEso;
  c.observers = observer_bit(Estimator::kMomentum) | observer_bit(Estimator::kAkfModel);
  c.momentum.gain = V3(S(50), S(80), S(120));
  c.eso.bandwidth = V3::Constant(S(150));
  const Friction<S> friction;
  ControlLoop<S> loop(this->robot, this->kT, c, &friction);
  MomentumObserver<S> momentum(c.momentum, this->robot, this->kT);
  Eso<S> eso(c.eso, this->robot.nominal_inertia(), this->kT);
  ModelAidedAkf<S> aided(c.akf, this->robot, this->kT, &friction);
  V3 tau;
  const auto expect_same = [&](int k) {
    EXPECT_TRUE(this->same(loop.estimate(Estimator::kMomentum), momentum.estimate())) << k;
    EXPECT_TRUE(this->same(loop.estimate(Estimator::kEso), eso.estimate())) << k;
    EXPECT_TRUE(this->same(loop.estimate(Estimator::kAkfModel), aided.estimate())) << k;
  };
  for (int k = 0; k < 40; ++k) {
    ControlInput<S> in = this->sample(k);
    const V3 u = loop.applied_torque();
    const bool missing = k == 25 || k == 26;
    in.valid = !missing;
    ASSERT_EQ(loop.step(in, tau), Status::kOk);
    MeasVec<S> z;
    z << in.theta, in.dtheta;
    if (missing) {
      const V3 held = momentum.estimate();
      momentum.skip();
      ASSERT_EQ(eso.predict(u), Status::kOk);
      ASSERT_EQ(aided.predict(u), Status::kOk);
      EXPECT_TRUE(this->same(loop.estimate(Estimator::kMomentum), held));
      for (const Estimator e : {Estimator::kMomentum, Estimator::kEso, Estimator::kAkfModel}) {
        EXPECT_EQ(loop.health(e), Health::kHeld) << to_string(e);
      }
    } else {
      ASSERT_EQ(momentum.step(in.theta, in.dtheta, u), Status::kOk);
      ASSERT_EQ(eso.step(in.theta, u), Status::kOk);
      ASSERT_EQ(aided.step(z, u), Status::kOk);
      EXPECT_EQ(loop.health(Estimator::kEso), Health::kFresh);
    }
    expect_same(k);
  }
  // ESO compensation: τ = PD + w λ ζ̂_eso, all fresh again after the gap (the fade recovers).
  EXPECT_GT(loop.compensation_weight(), S(0.9));

  // Off unless named or compensating; the paper's three always run.
  ControlLoop<S> plain(this->robot, this->kT, ControlLoopConfig<S>());
  ASSERT_EQ(plain.step(this->sample(0), tau), Status::kOk);
  for (const Estimator e : {Estimator::kMomentum, Estimator::kEso, Estimator::kAkfModel}) {
    EXPECT_EQ(plain.health(e), Health::kOff) << to_string(e);
    EXPECT_TRUE(plain.estimate(e).isZero());
  }
  EXPECT_EQ(plain.health(Estimator::kAkf), Health::kFresh);
}

TYPED_TEST(FaultTest, ObserversAndTheModelAidedAkfAreValidated) {
  using S = TypeParam;
  ControlLoopConfig<S> c;
  c.observers = 1u;  // the AKF's bit: not a baseline
  EXPECT_STREQ(c.validate().field, "observers");
  EXPECT_STREQ(c.validate().section, "controller");
  c.observers = 0;
  c.akf_decoupled = true;
  EXPECT_TRUE(c.validate().ok());
  c.compensation = Compensation::kAkfModel;  // the model-aided AKF extends the full filter
  EXPECT_STREQ(c.validate().field, "decoupled");
  EXPECT_STREQ(c.validate().section, "akf");
  c.compensation = Compensation::kNone;
  c.observers = observer_bit(Estimator::kAkfModel);
  EXPECT_FALSE(c.validate().ok());
  c.akf_decoupled = false;
  c.eso.bandwidth(1) = S(0);
  EXPECT_STREQ(c.validate().field, "bandwidth");
  EXPECT_STREQ(c.validate().section, "eso");
}

}  // namespace
