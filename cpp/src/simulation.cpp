// simulation.cpp — the closed-loop simulator of docs/simulation.md.
#include "deltaest/simulation/simulator.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "deltaest/format.hpp"

namespace deltaest {

template class Plant<double>;
template class Plant<float>;
template class Sensors<double>;
template class Sensors<float>;
template class Drive<double>;
template class Drive<float>;
template class FaultInjector<double>;
template class FaultInjector<float>;

namespace {

template <typename Derived>
std::string format(const Eigen::MatrixBase<Derived>& v) {
  std::ostringstream os;
  os.precision(6);
  os << "[" << v(0) << ", " << v(1) << ", " << v(2) << "]";
  return os.str();
}

/// An ExternalPlant behind the member functions the loop calls on the analytic Plant.
class ExternalAdapter {
 public:
  using V3 = Vec3<double>;
  explicit ExternalAdapter(ExternalPlant& plant) : plant_(plant) {}

  Status set_state(const V3& theta, const V3& dtheta) {
    plant_.set_state(theta, dtheta);
    sample_.theta = theta;
    sample_.dtheta = dtheta;
    return Status::kOk;
  }
  Status step(const V3& tau) {
    plant_.step(tau);
    return Status::kOk;
  }
  Status set_robot(const DeltaParams<double>& params) {
    plant_.set_robot(params);
    return Status::kOk;
  }
  /// θ̈ and the platform position from the plant; J and J̇ are not the plant's to give, so
  /// `kin` holds NaN there and the accelerometer reads platform_acceleration() instead.
  Status acceleration(const V3& tau, V3& ddtheta, KinematicsData<double>& kin) {
    sample_ = plant_.sample(tau);
    if (!sample_.theta.allFinite() || !sample_.dtheta.allFinite() ||
        !sample_.ddtheta.allFinite() || !sample_.p.allFinite() || !sample_.accel.allFinite()) {
      return Status::kNumericalFailure;
    }
    ddtheta = sample_.ddtheta;
    kin.p = sample_.p;
    kin.J.setConstant(std::numeric_limits<double>::quiet_NaN());
    kin.Jdot.setConstant(std::numeric_limits<double>::quiet_NaN());
    return Status::kOk;
  }
  const V3& platform_acceleration() const noexcept { return sample_.accel; }
  const V3& theta() const noexcept { return sample_.theta; }
  const V3& dtheta() const noexcept { return sample_.dtheta; }
  IntegratorStats stats() const { return plant_.stats(); }

 private:
  ExternalPlant& plant_;
  PlantSample sample_;
};

/// What the accelerometer reads: eq. (32) for the analytic plant, the plant's own otherwise.
template <typename Scalar>
Vec3<Scalar> accelerometer_input(const Plant<Scalar>& plant, const Vec3<Scalar>& ddtheta,
                                   const KinematicsData<Scalar>& kin) noexcept {
  return platform_acceleration(kin, ddtheta, plant.dtheta());
}
Vec3<double> accelerometer_input(const ExternalAdapter& plant, const Vec3<double>&,
                                   const KinematicsData<double>&) noexcept {
  return plant.platform_acceleration();
}

/// The closed loop of docs/simulation.md on `plant` (the analytic Plant or an ExternalAdapter),
/// `robot` the plant's parameters as a model; `cfg` is valid.
template <typename Scalar, typename PlantT>
SimulationResult run(const SimulationConfig<Scalar>& cfg, const DeltaRobot<Scalar>& robot,
                     PlantT& plant) {
  using V3 = Vec3<Scalar>;
  // The controller's model: trajectory planning, the AMB's kinematics, Ī of every estimator.
  const DeltaRobot<Scalar> model = cfg.model ? DeltaRobot<Scalar>(*cfg.model) : robot;
  const Trajectory<Scalar> trajectory(model, cfg.trajectory);
  ControlLoopConfig<Scalar> control = cfg.control;
  if (cfg.compensate_true) control.compensation = Compensation::kExternal;
  // The model-aided AKF's friction model: the plant's [friction], known exactly (or none).
  const Friction<Scalar> friction(cfg.friction);
  ControlLoop<Scalar> loop(model, cfg.dt, control, cfg.akf_model_friction ? &friction : nullptr);

  const auto n = static_cast<Eigen::Index>(cfg.samples());  // ≥ 1: validate() checked it

  // The whole desired motion is checked first, so that an unreachable trajectory is refused
  // before the run; the loop evaluates it again at each sample (the same pure function of t), so
  // that no memory grows with the run's length but the record.
  TrajectoryPoint<Scalar> ref;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Scalar t = Scalar(k) * cfg.dt;
    if (const Status s = trajectory.evaluate(t, ref); s != Status::kOk) {
      V3 p, dp, ddp;
      trajectory.task(t, p, dp, ddp);
      throw std::invalid_argument("trajectory leaves the workspace at t = " +
                                  format_number(double(t)) + " s, p = " + format(p) + " m: " +
                                  to_string(s));
    }
  }
  V3 theta0;
  if (const Status s = trajectory.initial_theta(theta0); s != Status::kOk) {
    throw std::invalid_argument(std::string("initial pose: ") + to_string(s));
  }
  if (const Status s = plant.set_state(theta0, V3::Zero()); s != Status::kOk) {
    throw std::invalid_argument(std::string("initial pose: ") + to_string(s));
  }

  SimulationResult r;
  const Eigen::Index every = static_cast<Eigen::Index>(cfg.record_every);  // ≥ 1: validated
  const auto rows = static_cast<Eigen::Index>(cfg.recorded_samples());
  r.samples = n;
  r.record_every = every;
  r.t = Eigen::VectorXd::LinSpaced(rows, 0.0, double(rows - 1)) * double(every);
  r.t *= double(cfg.dt);
  for (auto* c : {&r.theta, &r.theta_d, &r.dtheta, &r.tau, &r.zeta, &r.zeta_hat_akf,
                  &r.zeta_hat_lfdm, &r.zeta_hat_amb, &r.lam, &r.p, &r.p_d, &r.theta_m,
                  &r.dtheta_m, &r.accel_m}) {
    c->setZero(rows, 3);
  }
  SimulationResult::Channel* baselines[] = {&r.zeta_hat_momentum, &r.zeta_hat_eso,
                                            &r.zeta_hat_akf_model};
  for (int i = kPaperEstimators; i < kEstimators; ++i) {
    baselines[i - kPaperEstimators]->setZero(control.runs(Estimator(i)) ? rows : 0, 3);
  }
  r.health.setZero(rows, kEstimators);
  const Eigen::Index blocks = every > 1 ? rows : 0;
  r.block_sq_error.setZero(blocks, 3 * kEstimators);
  r.block_sq_tracking.setZero(blocks, 3);
  r.block_lam_min.setConstant(blocks, 3, std::numeric_limits<double>::infinity());
  FaultInjector<Scalar> faults(cfg.faults, cfg.seed);

  Sensors<Scalar> sensors(cfg.sensors, cfg.dt, cfg.seed, plant.theta());
  const Scalar inertia = model.nominal_inertia();  // ζ is defined against the model's Ī
  Drive<Scalar> drive(cfg.drive, cfg.seed);
  bool payload_pending = cfg.drive.payload_changes();

  for (Eigen::Index k = 0; k < n; ++k) {
    const Scalar t = Scalar(k) * cfg.dt;
    // The command held over [t_{k−1}, t_k], the torque the estimators are given, and what the
    // plant receives for it (docs/simulation.md, "Drive effects"): delayed, with noise, then
    // saturated by the drives (faults.torque_limit); before the first command, the zero torque
    // the loop starts from.
    const V3 tau_prev = loop.applied_torque();
    const V3 delivered = faults.saturate(k == 0 ? tau_prev : drive.deliver(tau_prev));
    auto fail = [&](const std::string& what, Status s, const std::string& hint = {}) {
      throw std::runtime_error(what + " failed at t = " + format_number(double(t)) +
                               " s, theta = " + format(plant.theta()) + ": " + to_string(s) +
                               (hint.empty() ? "" : "; " + hint));
    };
    if (k > 0) {
      if (const Status s = plant.step(delivered); s != Status::kOk) fail("plant integration", s);
    }
    if (payload_pending && t >= cfg.drive.payload_time) {  // from t_k on (validated)
      if (const Status s = plant.set_robot(cfg.robot_after_payload_change()); s != Status::kOk) {
        fail("payload change", s);
      }
      payload_pending = false;
    }
    V3 ddtheta;
    KinematicsData<Scalar> kin;
    if (const Status s = plant.acceleration(delivered, ddtheta, kin); s != Status::kOk) {
      fail("plant dynamics", s);
    }
    // True ζ, eq. (2), with the model's Ī, against the command the estimators are given: what
    // the drive does to it is part of the disturbance.
    const V3 zeta = tau_prev - inertia * ddtheta;

    ControlInput<Scalar> in;
    sensors.read(plant.theta(), accelerometer_input(plant, ddtheta, kin), in);
    if (const Status s = trajectory.evaluate(t, ref); s != Status::kOk) {
      fail("trajectory", s);  // checked before the run: unreachable
    }
    in.theta_d = ref.theta;
    in.zeta_external = zeta;
    faults.apply(t, in);  // after the sensor chain, whose memory keeps the fault-free reading
    V3 tau;
    if (const Status s = loop.step(in, tau); s != Status::kOk) {
      fail(std::string("control step (") + loop.failed_stage() + ")", s);
    }
    for (int i = 0; i < kEstimators; ++i) {
      const Estimator e = Estimator(i);
      ++r.health_counts[std::size_t(i)][std::size_t(loop.health(e))];
      if (loop.failed_at(e) == k) {
        const Status s = loop.failure(e);
        r.failures[std::size_t(i)] = {k, s, to_string(s)};
      }
    }
    const Eigen::Index row = k / every;
    const Vec3<double> zeta_d = zeta.template cast<double>();
    if (blocks > 0) {  // the metrics of every sample, on the recorded (double) values
      for (int i = 0; i < kEstimators; ++i) {
        const Estimator e = Estimator(i);
        if (i >= kPaperEstimators && !control.runs(e)) continue;
        const Vec3<double> err = zeta_d - loop.estimate(e).template cast<double>();
        r.block_sq_error.row(row).template segment<3>(3 * i) += err.cwiseAbs2().transpose();
      }
      const Vec3<double> e =
          ref.theta.template cast<double>() - plant.theta().template cast<double>();
      r.block_sq_tracking.row(row) += e.cwiseAbs2().transpose();
      r.block_lam_min.row(row) =
          r.block_lam_min.row(row).cwiseMin(loop.lambda().template cast<double>().transpose());
    }
    if (k % every != 0) continue;

    for (int i = 0; i < kEstimators; ++i) {
      r.health(row, i) = std::int8_t(loop.health(Estimator(i)));
    }
    r.theta.row(row) = plant.theta().template cast<double>().transpose();
    r.theta_d.row(row) = ref.theta.template cast<double>().transpose();
    r.dtheta.row(row) = plant.dtheta().template cast<double>().transpose();
    r.tau.row(row) = tau.template cast<double>().transpose();
    r.zeta.row(row) = zeta_d.transpose();
    r.zeta_hat_akf.row(row) = loop.akf_estimate().template cast<double>().transpose();
    r.zeta_hat_lfdm.row(row) = loop.lfdm_estimate().template cast<double>().transpose();
    r.zeta_hat_amb.row(row) = loop.amb_estimate().template cast<double>().transpose();
    for (int i = kPaperEstimators; i < kEstimators; ++i) {
      SimulationResult::Channel& c = *baselines[i - kPaperEstimators];
      if (c.rows() > 0) {
        c.row(row) = loop.estimate(Estimator(i)).template cast<double>().transpose();
      }
    }
    r.lam.row(row) = loop.lambda().template cast<double>().transpose();
    r.p.row(row) = kin.p.template cast<double>().transpose();
    r.p_d.row(row) = ref.p.template cast<double>().transpose();
    r.theta_m.row(row) = in.theta.template cast<double>().transpose();
    r.dtheta_m.row(row) = in.dtheta.template cast<double>().transpose();
    r.accel_m.row(row) = in.accel.template cast<double>().transpose();
  }
  r.plant_stats = plant.stats();
  r.faults = faults.counts();
  return r;
}

}  // namespace

template <typename Scalar>
SimulationResult simulate(const SimulationConfig<Scalar>& cfg) {
  detail::require(cfg.validate());
  if (cfg.plant.kind != PlantKind::kAnalytic) {
    throw std::invalid_argument(
        "plant.kind = mujoco is a plant of the Python package: run it with deltaest.simulate "
        "(pip install 'deltaest[mujoco]'), or give simulate() an ExternalPlant");
  }
  const DeltaRobot<Scalar> robot(cfg.robot);  // the plant
  Plant<Scalar> plant(robot, Friction<Scalar>(cfg.friction), cfg.dt, cfg.plant);
  return run(cfg, robot, plant);
}

SimulationResult simulate(const SimulationConfig<double>& cfg, ExternalPlant& external) {
  detail::require(cfg.validate());  // the plant's settings too (the analytic plant's unused)
  const DeltaRobot<double> robot(cfg.robot);
  ExternalAdapter plant(external);
  return run(cfg, robot, plant);
}

template SimulationResult simulate<double>(const SimulationConfig<double>&);
template SimulationResult simulate<float>(const SimulationConfig<float>&);

}  // namespace deltaest
