// test_sensors.cpp — the sensor chain of paper §6 (Sensors, simulation/sensors.hpp) against its
// defining formulas, for double and float, and the run length rule of SimulationConfig.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "deltaest/sim.hpp"

namespace deltaest {
namespace {

template <typename S>
class SensorsTest : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(SensorsTest, Scalars);

template <typename S>
KinematicsData<S> kinematics_at(const DeltaRobot<S>& robot, const Vec3<S>& theta,
                                const Vec3<S>& dtheta) {
  KinematicsData<S> kin;
  EXPECT_EQ(robot.kinematics(theta, dtheta, kin), Status::kOk);
  return kin;
}

// Without noise, θ̇_m is the backward difference of the encoder angles, starting from θ0, and the
// accelerometer reads J θ̈ + J̇ θ̇ + bias, eq. (32).
TYPED_TEST(SensorsTest, NoiselessReadingsAreTheirDefinitions) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  SensorConfig<S> cfg;
  cfg.velocity_noise_var = 0;
  cfg.accel_noise_var = 0;
  cfg.accel_bias = V3(S(0.1), S(-0.2), S(0.3));
  const S dt = S(1e-3);
  const DeltaRobot<S> robot;
  const V3 theta0(S(0.3), S(0.4), S(0.5));
  Sensors<S> sensors(cfg, dt, /*seed=*/3, theta0);

  const V3 theta1 = theta0 + V3(S(1e-3), S(-2e-3), S(5e-4));
  const V3 dtheta(S(1), S(-2), S(0.5));
  const V3 ddtheta(S(3), S(1), S(-4));
  const KinematicsData<S> kin = kinematics_at(robot, theta1, dtheta);
  ControlInput<S> in;
  in.theta_d = V3::Constant(S(7));  // not the sensors' field: left alone
  sensors.read(theta1, dtheta, ddtheta, kin, in);
  EXPECT_EQ(in.theta, theta1);
  EXPECT_EQ(in.dtheta, ((theta1 - theta0) / dt).eval());
  EXPECT_EQ(in.accel, (kin.J * ddtheta + kin.Jdot * dtheta + cfg.accel_bias).eval());
  EXPECT_EQ(in.theta_d, V3::Constant(S(7)));

  // The next difference starts from this reading.
  const V3 theta2 = theta1 + V3::Constant(S(2e-3));
  sensors.read(theta2, dtheta, ddtheta, kin, in);
  EXPECT_EQ(in.dtheta, ((theta2 - theta1) / dt).eval());
}

// An encoder of N counts per revolution reads the nearest of its steps 2π/N; 0 counts: exact.
TYPED_TEST(SensorsTest, EncoderQuantises) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  const int counts = 4096;
  const double q = 2 * kPi / counts;
  const V3 theta(S(10.4 * q), S(-3.7 * q), S(0.49 * q));
  const V3 rounded = Sensors<S>::encoder(theta, counts);
  EXPECT_NEAR(double(rounded(0)), 10 * q, 1e-6);
  EXPECT_NEAR(double(rounded(1)), -4 * q, 1e-6);
  EXPECT_EQ(rounded(2), S(0));
  EXPECT_EQ(Sensors<S>::encoder(theta, 0), theta);
}

// Noise: the velocity and accelerometer channels draw N(0, var) from the run's own SplitMix64,
// six normals per sample (velocity first), so the same seed gives the same readings.
TYPED_TEST(SensorsTest, NoiseIsSeededAndHasTheConfiguredVariance) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  SensorConfig<S> cfg;
  cfg.velocity_noise_var = S(0.04);
  cfg.accel_noise_var = S(0.25);
  const S dt = S(1e-3);
  const DeltaRobot<S> robot;
  V3 theta;
  ASSERT_EQ(robot.ik(V3(S(0), S(0), S(-0.42)), theta), Status::kOk);
  const KinematicsData<S> kin = kinematics_at(robot, theta, V3(V3::Zero()));
  Sensors<S> a(cfg, dt, 11, theta), b(cfg, dt, 11, theta);
  SplitMix64 rng(11);
  const int n = 20000;
  double sum_v = 0, sum_a = 0;
  for (int k = 0; k < n; ++k) {
    ControlInput<S> ia, ib;
    a.read(theta, V3::Zero(), V3::Zero(), kin, ia);
    b.read(theta, V3::Zero(), V3::Zero(), kin, ib);
    ASSERT_EQ(ia.dtheta, ib.dtheta);
    ASSERT_EQ(ia.accel, ib.accel);
    const double nv0 = rng.normal();
    for (int i = 0; i < 5; ++i) rng.normal();
    ASSERT_EQ(ia.dtheta(0), S(std::sqrt(cfg.velocity_noise_var) * S(nv0)));
    sum_v += double(ia.dtheta.squaredNorm());
    sum_a += double(ia.accel.squaredNorm());
  }
  EXPECT_NEAR(sum_v / (3 * n), 0.04, 0.04 * 0.05);
  EXPECT_NEAR(sum_a / (3 * n), 0.25, 0.25 * 0.05);
}

// The accelerometer's bandwidth: its step response is 1 − e^(−2π f_c k T) at sample k, and a
// latency of d samples shifts the reading by d (the first reading held before it). With
// J = I and J̇ = 0 the acceleration the sensor sees is θ̈ itself.
TYPED_TEST(SensorsTest, AccelerometerBandIsAFirstOrderLowPassThenALatency) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  const double fc = 20, dt = 1e-3;
  const int d = 3;
  KinematicsData<S> kin;
  kin.J.setIdentity();
  kin.Jdot.setZero();
  SensorConfig<S> cfg;
  cfg.velocity_noise_var = 0;
  cfg.accel_noise_var = 0;
  cfg.accel_cutoff_hz = S(fc);
  Sensors<S> band(cfg, S(dt), 1, V3::Zero());
  cfg.accel_latency = d;
  Sensors<S> late(cfg, S(dt), 1, V3::Zero());
  std::vector<V3> readings;
  for (int k = 0; k <= 100; ++k) {
    const V3 dd = k == 0 ? V3::Zero() : V3(S(1), S(-2), S(0.5));
    ControlInput<S> a, b;
    band.read(V3::Zero(), V3::Zero(), dd, kin, a);
    late.read(V3::Zero(), V3::Zero(), dd, kin, b);
    const double step = k == 0 ? 0 : 1 - std::exp(-2 * kPi * fc * k * dt);
    const double tol = std::is_same_v<S, float> ? 1e-5 : 1e-12;
    EXPECT_NEAR(double(a.accel(0)), step, tol) << k;
    EXPECT_NEAR(double(a.accel(1)), -2 * step, 2 * tol) << k;
    readings.push_back(a.accel);
    EXPECT_EQ(b.accel, readings[std::size_t(std::max(k - d, 0))]) << k;
  }
}

TYPED_TEST(SensorsTest, AccelerometerBandOutOfRangeIsRefused) {
  using S = TypeParam;
  SensorConfig<S> cfg;
  cfg.accel_latency = kMaxSensorLatency + 1;
  EXPECT_STREQ(cfg.validate().field, "accel_latency");
  cfg.accel_latency = kMaxSensorLatency;
  EXPECT_TRUE(cfg.validate().ok());
  cfg.accel_cutoff_hz = S(-1);
  EXPECT_STREQ(cfg.validate().field, "accel_cutoff_hz");
  cfg.accel_cutoff_hz = std::numeric_limits<S>::quiet_NaN();
  EXPECT_STREQ(cfg.validate().field, "accel_cutoff_hz");
}

// The drive delivers the command of d samples ago (the first one until then), and its noise
// comes from a stream of its own.
TYPED_TEST(SensorsTest, DriveDelaysTheCommandAndAddsItsNoise) {
  using S = TypeParam;
  using V3 = Vec3<S>;
  DriveConfig<S> cfg;
  cfg.delay = 5;
  ASSERT_TRUE(cfg.validate().ok());
  Drive<S> drive(cfg, 9);
  for (int k = 0; k < 200; ++k) {
    const V3 out = drive.deliver(V3::Constant(S(k)));
    EXPECT_EQ(out, V3::Constant(S(std::max(k - 5, 0)))) << k;
  }
  cfg.delay = 0;
  cfg.torque_noise_var = S(0.25);
  Drive<S> noisy(cfg, 9);
  SplitMix64 rng(9 ^ Drive<S>::kDriveNoiseStream);
  for (int k = 0; k < 10; ++k) {
    const V3 out = noisy.deliver(V3::Constant(S(1)));
    for (int i = 0; i < 3; ++i) EXPECT_EQ(out(i), S(1) + S(0.5) * S(rng.normal()));
  }
  cfg.delay = kMaxDriveDelay + 1;
  EXPECT_STREQ(cfg.validate().field, "delay");
}

TEST(SimulationConfigTest, DurationOfLessThanOneSampleIsRefused) {
  SimulationConfig<double> cfg;
  cfg.dt = 2e-3;
  cfg.duration = 1.5e-3;
  const ConfigError e = cfg.validate();
  EXPECT_EQ(e.status, Status::kInvalidConfig);
  EXPECT_STREQ(e.field, "duration");
  EXPECT_EQ(describe(e), "duration must be at least one sample time dt, got 0.0015");
  cfg.duration = 2e-3;
  EXPECT_TRUE(cfg.validate().ok());
  EXPECT_EQ(cfg.samples(), 1);
  cfg.duration = 10;
  cfg.dt = 1e-3;
  EXPECT_EQ(cfg.samples(), 10000);
}

TEST(SimulationConfigTest, RecordEveryOfLessThanOneIsRefused) {
  SimulationConfig<double> cfg;
  for (const std::int64_t bad : {std::int64_t(0), std::int64_t(-1)}) {
    cfg.record_every = bad;
    const ConfigError e = cfg.validate();
    EXPECT_STREQ(e.field, "record_every");
    EXPECT_EQ(describe(e), "record_every must be at least 1, got " + std::to_string(bad));
    EXPECT_EQ(cfg.recorded_samples(), 0);
  }
  cfg.record_every = 3;
  EXPECT_TRUE(cfg.validate().ok());
  EXPECT_EQ(cfg.recorded_samples(), 3334);  // ceil(10000 / 3)
}

// The plant's settings are checked with the rest: in [plant], but substeps, a top-level key.
TEST(SimulationConfigTest, PlantSettingsAreCheckedWithTheRest) {
  SimulationConfig<double> cfg;
  cfg.plant.tolerance = 0;
  EXPECT_EQ(describe(cfg.validate()),
            "plant.tolerance must be finite, at least 16 machine epsilons and below 1, got 0");
  cfg.plant = {};
  cfg.plant.max_steps = 0;
  EXPECT_EQ(path(cfg.validate()), "plant.max_steps");
  cfg.plant = {};
  cfg.plant.substeps = 0;  // checked whatever the integrator: the key is refused as given
  EXPECT_EQ(describe(cfg.validate()), "substeps must be at least 1, got 0");
  cfg.plant.substeps = 1;
  EXPECT_TRUE(cfg.validate().ok());
}

// A run recorded every m-th sample is the same run: its rows are the full record's rows 0, m,
// 2m, …, and its block statistics sum (and take the minimum) over every sample of the full record.
template <typename S>
class RecordEveryTest : public ::testing::Test {};
TYPED_TEST_SUITE(RecordEveryTest, Scalars);

TYPED_TEST(RecordEveryTest, RowsAreEveryMthSampleAndBlocksCoverEverySample) {
  using S = TypeParam;
  SimulationConfig<S> c;
  c.duration = S(0.203);  // 203 samples: the last block of 10 is partial
  c.plant.substeps = 5;
  c.control.compensation = Compensation::kAkf;
  c.faults.dropout_prob = S(0.1);
  const SimulationResult full = simulate(c);
  c.record_every = 10;
  const SimulationResult dec = simulate(c);
  ASSERT_EQ(full.samples, 203);
  ASSERT_EQ(dec.samples, 203);
  ASSERT_EQ(dec.t.size(), 21);
  EXPECT_EQ(full.block_sq_error.rows(), 0);  // every sample recorded: no blocks
  ASSERT_EQ(dec.block_sq_error.rows(), 21);
  for (Eigen::Index i = 0; i < 21; ++i) {
    const Eigen::Index k = 10 * i;
    EXPECT_EQ(dec.t(i), full.t(k));
    EXPECT_TRUE(dec.theta.row(i) == full.theta.row(k));
    EXPECT_TRUE(dec.zeta_hat_akf.row(i) == full.zeta_hat_akf.row(k));
    EXPECT_TRUE(dec.lam.row(i) == full.lam.row(k));
    EXPECT_TRUE(dec.health.row(i) == full.health.row(k));
    Eigen::RowVector3d sq_akf = Eigen::RowVector3d::Zero(), sq_e = sq_akf;
    Eigen::RowVector3d lam_min = full.lam.row(k);
    for (Eigen::Index j = k; j < std::min<Eigen::Index>(k + 10, 203); ++j) {
      sq_akf += (full.zeta.row(j) - full.zeta_hat_akf.row(j)).cwiseAbs2();
      sq_e += (full.theta_d.row(j) - full.theta.row(j)).cwiseAbs2();
      lam_min = lam_min.cwiseMin(full.lam.row(j));
    }
    EXPECT_TRUE(dec.block_sq_error.row(i).template segment<3>(0) == sq_akf) << i;
    EXPECT_TRUE(dec.block_sq_tracking.row(i) == sq_e) << i;
    EXPECT_TRUE(dec.block_lam_min.row(i) == lam_min) << i;
  }
  for (int e = 0; e < kEstimators; ++e) {
    std::array<std::int64_t, 4> counted{};
    for (Eigen::Index k = 0; k < 203; ++k) ++counted[std::size_t(full.health(k, e))];
    EXPECT_EQ(full.health_counts[std::size_t(e)], counted);
    EXPECT_EQ(dec.health_counts[std::size_t(e)], counted);
  }
  EXPECT_GT(full.health_counts[0][1], 0);  // the dropouts held the AKF
}

}  // namespace
}  // namespace deltaest

namespace deltaest {
namespace {

/// The analytic plant behind the ExternalPlant interface, as a multibody plant would be.
class AnalyticBehindTheInterface : public ExternalPlant {
 public:
  explicit AnalyticBehindTheInterface(const SimulationConfig<double>& c)
      : plant_(DeltaRobot<double>(c.robot), Friction<double>(c.friction), c.dt, c.plant) {}
  void set_state(const Vec3<double>& theta, const Vec3<double>& dtheta) override {
    ASSERT_EQ(plant_.set_state(theta, dtheta), Status::kOk);
  }
  void step(const Vec3<double>& tau) override { ASSERT_EQ(plant_.step(tau), Status::kOk); }
  void set_robot(const DeltaParams<double>& params) override {
    ASSERT_EQ(plant_.set_robot(params), Status::kOk);
    ++robot_changes;
  }
  PlantSample sample(const Vec3<double>& tau) override {
    PlantSample s;
    KinematicsData<double> kin;
    EXPECT_EQ(plant_.acceleration(tau, s.ddtheta, kin), Status::kOk);
    s.theta = plant_.theta();
    s.dtheta = plant_.dtheta();
    s.p = kin.p;
    s.accel = platform_acceleration(kin, s.ddtheta, s.dtheta);
    return s;
  }
  IntegratorStats stats() const override { return plant_.stats(); }
  int robot_changes = 0;

 private:
  Plant<double> plant_;
};

// simulate() on an ExternalPlant reads what the plant reports and nothing else: with the analytic
// plant behind the interface, every channel of the record is bit for bit that of simulate(c),
// a payload change and the band-limited accelerometer included.
TEST(ExternalPlantSimulation, AnalyticPlantBehindTheInterfaceGivesTheSameRecord) {
  SimulationConfig<double> c;
  c.duration = 0.5;
  c.plant.substeps = 10;
  c.control.compensation = Compensation::kAmb;
  c.drive.payload_change = 0.1;
  c.drive.payload_time = 0.2;
  c.sensors.accel_cutoff_hz = 80;
  const SimulationResult a = simulate(c);
  AnalyticBehindTheInterface plant(c);
  const SimulationResult b = simulate(c, plant);
  EXPECT_EQ(plant.robot_changes, 1);
  for (const auto& [x, y] : {std::pair(&a.theta, &b.theta), std::pair(&a.tau, &b.tau),
                             std::pair(&a.zeta, &b.zeta), std::pair(&a.accel_m, &b.accel_m),
                             std::pair(&a.p, &b.p), std::pair(&a.zeta_hat_amb, &b.zeta_hat_amb),
                             std::pair(&a.zeta_hat_akf, &b.zeta_hat_akf)}) {
    EXPECT_TRUE(*x == *y);
  }
  EXPECT_EQ(a.plant_stats.evaluations, b.plant_stats.evaluations);
  // And the analytic simulate() refuses the plant it cannot build.
  c.plant.kind = PlantKind::kMujoco;
  EXPECT_THROW(simulate(c), std::invalid_argument);
}

}  // namespace
}  // namespace deltaest
