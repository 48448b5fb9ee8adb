// bind_simulation.cpp — Python bindings of the controller pieces and the closed-loop simulator:
// every configuration struct of the loop as a class with fields (config_class.hpp), the PD
// controller, the adaptive gain, and `_simulate(SimulationConfig)`, which runs the whole loop
// in C++ with the GIL released. deltaest.Scenario converts scenario dicts to SimulationConfig.
#include <pybind11/pybind11.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "config_class.hpp"
#include "convert.hpp"
#include "signature.hpp"
#include "deltaest/control/adaptive_gain.hpp"
#include "deltaest/control/control_loop.hpp"
#include "deltaest/control/pd_controller.hpp"
#include "deltaest/simulation/simulator.hpp"

namespace deltaest::python {

namespace {

using Pd = PdConfig<double>;
using Gain = AdaptiveGainConfig<double>;
using Sensors = SensorConfig<double>;
using DriveCfg = DriveConfig<double>;
using Traj = TrajectoryConfig<double>;
using Loop = ControlLoopConfig<double>;
using Sim = SimulationConfig<double>;
using PlantCfg = PlantConfig<double>;
using Faults = FaultConfig<double>;

const Choices<TrajectoryKind> kTrajectoryKinds = {{"paper", TrajectoryKind::kPaper},
                                                  {"circle", TrajectoryKind::kCircle},
                                                  {"adept", TrajectoryKind::kAdept}};

/// The fields each kind of a configuration reads: a field and the kinds that read it.
template <typename Kind>
using FieldKinds = std::vector<std::pair<const char*, std::vector<Kind>>>;

/// The trajectory fields each kind uses (docs/simulation.md, "Reference trajectories").
const FieldKinds<TrajectoryKind> kTrajectoryFieldKinds = {
    {"kind", {TrajectoryKind::kPaper, TrajectoryKind::kCircle, TrajectoryKind::kAdept}},
    {"center", {TrajectoryKind::kPaper, TrajectoryKind::kCircle}},
    {"radius", {TrajectoryKind::kPaper, TrajectoryKind::kCircle}},
    {"height", {TrajectoryKind::kPaper}},
    {"period", {TrajectoryKind::kPaper, TrajectoryKind::kCircle}},
    {"scale", {TrajectoryKind::kAdept}},
    {"z_low", {TrajectoryKind::kAdept}},
    {"move_time", {TrajectoryKind::kAdept}},
    {"dwell", {TrajectoryKind::kAdept}},
    {"start", {TrajectoryKind::kPaper, TrajectoryKind::kCircle, TrajectoryKind::kAdept}}};

const Choices<PlantKind> kPlantKinds = {{"analytic", PlantKind::kAnalytic},
                                        {"mujoco", PlantKind::kMujoco}};

/// The plant fields each kind reads (docs/simulation.md, "Plant integration" and "The multibody
/// plant"): the analytic plant its integrator's, the MuJoCo plant its own RK4 and model's.
const FieldKinds<PlantKind> kPlantFieldKinds = {
    {"kind", {PlantKind::kAnalytic, PlantKind::kMujoco}},
    {"integrator", {PlantKind::kAnalytic}},
    {"substeps", {PlantKind::kAnalytic}},
    {"tolerance", {PlantKind::kAnalytic}},
    {"max_steps", {PlantKind::kAnalytic}},
    {"forearm", {PlantKind::kMujoco}},
    {"mujoco_substeps", {PlantKind::kMujoco}},
    {"jdot", {PlantKind::kMujoco}},
    {"constraint_timeconst", {PlantKind::kMujoco}}};

/// The value of `choices` named `v`, or deltaest.Error naming "kind".
template <typename Kind>
Kind kind_named(const Choices<Kind>& choices, const py::handle& v) {
  if (py::isinstance<py::str>(v)) {
    const std::string s = v.cast<std::string>();
    for (const auto& [name, k] : choices)
      if (s == name) return k;
  }
  raise_error("kind must be one of " + choice_names(choices) + ", got " + repr_of(v), "kind");
}

TrajectoryKind kind_named(const py::handle& v) { return kind_named(kTrajectoryKinds, v); }

/// The static method keys_of(kind) of `cls`: the fields that a configuration of that kind reads,
/// in order (deltaest.Scenario refuses the others, given a value of their own).
template <typename T, typename Kind>
void def_keys_of(py::class_<T>& cls, const Choices<Kind>& choices,
                 const FieldKinds<Kind>& table, const char* doc) {
  cls.def_static(
      "keys_of",
      [&choices, &table](const std::string& kind) {
        const Kind k = kind_named(choices, py::str(kind));
        py::list keys;
        for (const auto& [name, kinds] : table) {
          if (std::find(kinds.begin(), kinds.end(), k) != kinds.end()) keys.append(name);
        }
        return py::tuple(keys);
      },
      py::arg("kind"), doc);
}

/// The Python names of the Estimator values, in order.
const char* const kEstimatorNames[kEstimators] = {"akf",      "lfdm", "amb",
                                                  "momentum", "eso",  "akf_model"};

/// ControlLoopConfig::observers as a list of names.
py::list observer_names(unsigned bits) {
  py::list out;
  for (int i = kPaperEstimators; i < kEstimators; ++i) {
    if (bits & observer_bit(Estimator(i))) out.append(kEstimatorNames[i]);
  }
  return out;
}

/// The bits of a sequence of baseline names ("momentum", "eso", "akf_model").
unsigned observer_bits(const py::handle& v) {
  const std::string n = "observers";
  const std::string accepted = "a list of names among momentum, eso, akf_model";
  if (py::isinstance<py::str>(v) || !py::isinstance<py::sequence>(v)) {
    raise_error(n + " must be " + accepted + ", got " + repr_of(v), n);
  }
  unsigned bits = 0;
  for (const py::handle item : py::reinterpret_borrow<py::sequence>(v)) {
    bool found = false;
    if (py::isinstance<py::str>(item)) {
      const std::string s = item.cast<std::string>();
      for (int i = kPaperEstimators; i < kEstimators; ++i) {
        if (s == kEstimatorNames[i]) bits |= observer_bit(Estimator(i)), found = true;
      }
    }
    if (!found) {
      raise_error(n + " must be " + accepted + " (the paper's three always run), got " +
                      repr_of(item) + " in " + repr_of(v),
                  n);
    }
  }
  return bits;
}

/// SimulationConfig::validate (which requires at least one sample).
void validate_simulation(const Sim& c) { raise_if_invalid(c.validate()); }

/// A NumPy array that takes over `m` (row-major, or a vector): no copy, so a long run's record is
/// never held twice. A vector becomes 1-D, a matrix (rows × cols).
template <typename M>
py::array owned(M&& m) {
  using Matrix = std::decay_t<M>;
  auto* held = new Matrix(std::move(m));
  py::capsule owner(held, [](void* p) { delete static_cast<Matrix*>(p); });
  using T = typename Matrix::Scalar;
  if constexpr (Matrix::ColsAtCompileTime == 1) {
    return py::array_t<T>({static_cast<py::ssize_t>(held->size())}, held->data(), owner);
  } else {
    return py::array_t<T>({static_cast<py::ssize_t>(held->rows()),
                           static_cast<py::ssize_t>(held->cols())},
                          held->data(), owner);
  }
}

py::dict record(SimulationResult&& r) {
  py::dict out;
  out["samples"] = r.samples;
  out["record_every"] = r.record_every;
  out["t"] = owned(std::move(r.t));
  out["theta"] = owned(std::move(r.theta));
  out["theta_d"] = owned(std::move(r.theta_d));
  out["dtheta"] = owned(std::move(r.dtheta));
  out["tau"] = owned(std::move(r.tau));
  out["zeta"] = owned(std::move(r.zeta));
  out["zeta_hat_akf"] = owned(std::move(r.zeta_hat_akf));
  out["zeta_hat_lfdm"] = owned(std::move(r.zeta_hat_lfdm));
  out["zeta_hat_amb"] = owned(std::move(r.zeta_hat_amb));
  // The baselines' estimates, for those the loop ran only.
  if (r.zeta_hat_momentum.rows() > 0) out["zeta_hat_momentum"] = owned(std::move(r.zeta_hat_momentum));
  if (r.zeta_hat_eso.rows() > 0) out["zeta_hat_eso"] = owned(std::move(r.zeta_hat_eso));
  if (r.zeta_hat_akf_model.rows() > 0) {
    out["zeta_hat_akf_model"] = owned(std::move(r.zeta_hat_akf_model));
  }
  out["lam"] = owned(std::move(r.lam));
  out["p"] = owned(std::move(r.p));
  out["p_d"] = owned(std::move(r.p_d));
  out["plant_evaluations"] = r.plant_stats.evaluations;
  out["plant_steps"] = r.plant_stats.accepted;
  out["plant_rejected"] = r.plant_stats.rejected;
  out["theta_m"] = owned(std::move(r.theta_m));
  out["dtheta_m"] = owned(std::move(r.dtheta_m));
  out["accel_m"] = owned(std::move(r.accel_m));
  out["health"] = owned(std::move(r.health));
  py::list counts;  // by Estimator: the samples of each Health (fresh, held, failed, off)
  for (const auto& c : r.health_counts) counts.append(py::make_tuple(c[0], c[1], c[2], c[3]));
  out["health_counts"] = counts;
  if (r.record_every > 1) {
    out["block_sq_error"] = owned(std::move(r.block_sq_error));
    out["block_sq_tracking"] = owned(std::move(r.block_sq_tracking));
    out["block_lam_min"] = owned(std::move(r.block_lam_min));
  }
  py::dict failures;
  for (int i = 0; i < kEstimators; ++i) {
    const SimulationResult::Failure& f = r.failures[std::size_t(i)];
    if (f.sample < 0) continue;
    py::dict d;
    d["sample"] = f.sample;
    d["status"] = py::module_::import("deltaest._core").attr("Status")(int(f.status));
    d["reason"] = f.reason;
    failures[kEstimatorNames[i]] = d;
  }
  out["failures"] = failures;
  py::dict faults;
  faults["dropped"] = r.faults.dropped;
  faults["nan_channels"] = r.faults.nan_channels;
  faults["accel_dropped"] = r.faults.accel_dropped;
  faults["stuck"] = r.faults.stuck;
  faults["saturated"] = r.faults.saturated;
  out["fault_counts"] = faults;
  return out;
}


/// An ExternalPlant implemented in Python (deltaest.mujoco_plant.MujocoPlant): each call takes
/// the GIL, which run_external() released.
class PyExternalPlant : public ExternalPlant {
 public:
  using ExternalPlant::ExternalPlant;
  void set_state(const Vec3<double>& theta, const Vec3<double>& dtheta) override {
    py::gil_scoped_acquire gil;
    call("set_state")(to_numpy(theta), to_numpy(dtheta));
  }
  void step(const Vec3<double>& tau) override {
    py::gil_scoped_acquire gil;
    call("step")(to_numpy(tau));
  }
  void set_robot(const DeltaParams<double>& params) override {
    py::gil_scoped_acquire gil;
    call("set_robot")(params);
  }
  PlantSample sample(const Vec3<double>& tau) override {
    py::gil_scoped_acquire gil;
    const py::object out = call("sample")(to_numpy(tau));
    if (!py::isinstance<py::tuple>(out) || py::len(out) != 5) {
      raise_error("ExternalPlant.sample must return (theta, dtheta, ddtheta, p, accel), got " +
                      repr_of(out),
                  "plant");
    }
    const py::tuple t = out.cast<py::tuple>();
    PlantSample s;
    s.theta = to_vec3(t[0], "theta");
    s.dtheta = to_vec3(t[1], "dtheta");
    s.ddtheta = to_vec3(t[2], "ddtheta");
    s.p = to_vec3(t[3], "p");
    s.accel = to_vec3(t[4], "accel");
    return s;
  }
  IntegratorStats stats() const override {
    py::gil_scoped_acquire gil;
    const py::tuple t = call("stats")().cast<py::tuple>();
    IntegratorStats s;
    s.evaluations = t[0].cast<std::int64_t>();
    s.accepted = t[1].cast<std::int64_t>();
    s.rejected = t[2].cast<std::int64_t>();
    return s;
  }

 private:
  py::function call(const char* name) const {
    py::function f = py::get_override(static_cast<const ExternalPlant*>(this), name);
    if (!f) raise_error(std::string("ExternalPlant subclass must define ") + name + "()", "plant");
    return f;
  }
};

template <typename Run>
py::dict run_with(const Run& simulate_it) {
  SimulationResult r;
  try {
    py::gil_scoped_release release;
    r = simulate_it();
  } catch (const ConfigException& e) {
    raise_if_invalid(e.error());
  } catch (const std::invalid_argument& e) {
    raise_error(e.what(), "");
  } catch (const std::runtime_error& e) {
    raise_error(e.what(), "", Status::kNumericalFailure);
  }
  return record(std::move(r));
}

py::dict run(const Sim& c) {
  return run_with([&] { return simulate(c); });
}

py::dict run_external(const Sim& c, ExternalPlant& plant) {
  return run_with([&] { return simulate(c, plant); });
}

void bind_configs(py::module_& m) {
  ConfigClass<Pd>(m, "PdConfig", "Gains of the PD controller of eq. (37).")
      .vector<kJoints>("kp", &Pd::kp, "Proportional gain k_p [N m/rad], one number or shape (3,).")
      .vector<kJoints>("kd", &Pd::kd, "Derivative gain k_d [N m s/rad], one number or shape (3,).")
      .number("n", &Pd::n, "Derivative filter pole N [rad/s].")
      .finish();

  ConfigClass<Gain>(m, "AdaptiveGainConfig", "The adaptive tuning gain lambda of eq. (35).")
      .vector<kJoints>("e_m", &Gain::e_m, "Error at which lambda reaches k_t [rad].")
      .vector<kJoints>("k_t", &Gain::k_t, "Smallest gain, in (0, 1].")
      .finish();

  ConfigClass<Sensors>(m, "SensorConfig",
                       "Sensor models of section 6: encoder, backward-difference velocity, "
                       "platform accelerometer.")
      .number("velocity_noise_var", &Sensors::velocity_noise_var,
              "Variance of the velocity pseudo-measurement noise [(rad/s)^2].")
      .number("accel_noise_var", &Sensors::accel_noise_var,
              "Variance of the accelerometer noise per axis [(m/s^2)^2].")
      .integer("encoder_counts", &Sensors::encoder_counts,
               "Encoder counts per revolution; 0 = exact angles.")
      .vector<kJoints>("accel_bias", &Sensors::accel_bias,
                       "Constant accelerometer bias [m/s^2], shape (3,).")
      .number("accel_cutoff_hz", &Sensors::accel_cutoff_hz,
              "Accelerometer bandwidth: first-order low-pass cut-off [Hz]; 0 = ideal.")
      .integer("accel_latency", &Sensors::accel_latency,
               "Samples between the acceleration and its reading, 0 to 64.")
      .finish();

  ConfigClass<DriveCfg>(m, "DriveConfig",
                        "Drive effects between the controller and the plant, and a payload "
                        "change (docs/simulation.md, \"Drive effects\"); all off by default.")
      .integer("delay", &DriveCfg::delay,
               "Actuation delay: samples between a torque command and the plant, 0 to 64.")
      .number("torque_noise_var", &DriveCfg::torque_noise_var,
              "Variance of the actuator torque noise per joint [(N m)^2].")
      .number("payload_change", &DriveCfg::payload_change,
              "Mass added to the payload m_p at payload_time [kg] (negative: a part placed).")
      .number("payload_time", &DriveCfg::payload_time, "When the payload changes [s].")
      .finish();

  ConfigClass<Traj> traj(m, "TrajectoryConfig",
                         "A desired trajectory (docs/simulation.md). Built with kind=..., the "
                         "other fields start from the defaults of that kind.");
  py::class_<Traj>& traj_cls = traj.base([](const py::kwargs& kw) {
        return kw.contains("kind") ? Traj::defaults(kind_named(kw["kind"])) : Traj();
      })
      .choice(
          "kind", kTrajectoryKinds, [](const Traj& t) { return t.kind; },
          [](Traj& t, TrajectoryKind k) { t.kind = k; }, "paper | circle | adept.")
      .vector<kJoints>("center", &Traj::center, "paper, circle: centre c [m], shape (3,).")
      .number("radius", &Traj::radius, "paper: a; circle: rho [m].")
      .number("height", &Traj::height, "paper: h [m].")
      .number("period", &Traj::period, "paper, circle: period 2 pi/omega [s].")
      .number("scale", &Traj::scale, "adept: scale of the 25/305/25 mm cycle.")
      .number("z_low", &Traj::z_low, "adept: pick/place height [m].")
      .number("move_time", &Traj::move_time, "adept: duration of one move [s].")
      .number("dwell", &Traj::dwell, "adept: rest at each end [s].")
      .choice(
          "start", Choices<bool>{{"home", true}, {"trajectory", false}},
          [](const Traj& t) { return t.start_home; },
          [](Traj& t, bool home) { t.start_home = home; },
          "home: at rest at theta = 0; trajectory: at rest at IK(p_d(0)).")
      .finish();
  def_keys_of(traj_cls, kTrajectoryKinds, kTrajectoryFieldKinds,
              "The fields a trajectory of this kind uses, in order.");

  const Choices<Compensation> compensations = {{"none", Compensation::kNone},
                                               {"akf", Compensation::kAkf},
                                               {"lfdm", Compensation::kLfdm},
                                               {"amb", Compensation::kAmb},
                                               {"external", Compensation::kExternal},
                                               {"momentum", Compensation::kMomentum},
                                               {"eso", Compensation::kEso},
                                               {"akf_model", Compensation::kAkfModel}};
  ConfigClass<Loop>(m, "ControlLoopConfig",
                    "The controller side of one sample: the three estimators, the PD controller "
                    "and the compensation.")
      .nested("akf", &Loop::akf, "AkfConfig of the AKF.")
      .flag("akf_decoupled", &Loop::akf_decoupled,
            "Use the per-joint AKF approximation instead of the full filter.")
      .nested("lfdm", &Loop::lfdm, "LfdmConfig of the LFDM.")
      .nested("momentum", &Loop::momentum, "MomentumObserverConfig of the momentum observer.")
      .nested("eso", &Loop::eso, "EsoConfig of the ESO.")
      .computed(
          "observers", [](const Loop& c) -> py::object { return observer_names(c.observers); },
          [](Loop& c, const py::handle& v) { c.observers = observer_bits(v); },
          "The baselines run beside the paper's three: a list among momentum, eso, akf_model "
          "(the compensating one runs whatever this holds).")
      .nested("pd", &Loop::pd, "PdConfig of the PD controller.")
      .nested("gain", &Loop::gain, "AdaptiveGainConfig of lambda.")
      .choice(
          "compensation", compensations, [](const Loop& c) { return c.compensation; },
          [](Loop& c, Compensation v) { c.compensation = v; },
          "The estimate fed forward: none | akf | lfdm | amb | external | momentum | eso | "
          "akf_model.")
      .integer("fade_samples", &Loop::fade_samples,
               "Consecutive samples without a fresh compensating estimate over which the "
               "compensation fades out (and back in), >= 1.")
      .vector<kJoints>("torque_limit", &Loop::torque_limit,
                       "The controller's torque limit per joint [N m], finite; 0 = none.")
      .finish();

  ConfigClass<Faults>(m, "FaultConfig",
                      "Faults injected into a simulated run (docs/simulation.md, Faults); all off "
                      "by default.")
      .number("dropout_prob", &Faults::dropout_prob, "Probability that a whole sample is missing.")
      .number("nan_prob", &Faults::nan_prob,
              "Probability that one measured channel reads NaN, per channel and sample.")
      .number("accel_dropout_prob", &Faults::accel_dropout_prob,
              "Probability that the accelerometer sample is missing.")
      .computed(
          "stuck_encoder",
          [](const Faults& c) -> py::object {
            const auto& s = c.stuck_encoder;
            py::list l;
            l.append(py::int_(s.joint));
            l.append(py::float_(s.start));
            l.append(py::float_(s.stop));
            return l;
          },
          [](Faults& c, const py::handle& v) {
            const std::string n = "stuck_encoder";
            if (py::isinstance<py::str>(v) || !py::isinstance<py::sequence>(v) ||
                py::len(v) != 3) {
              raise_error(n + " must be [joint, start, stop] (joint 0, 1, 2 or -1 for none; "
                              "times in s), got " + repr_of(v),
                          n);
            }
            const py::sequence seq = py::reinterpret_borrow<py::sequence>(v);
            c.stuck_encoder.joint = static_cast<int>(to_integer(seq[0], n + "[0]", -1, 2));
            c.stuck_encoder.start = to_number(seq[1], n + "[1]");
            c.stuck_encoder.stop = to_number(seq[2], n + "[2]");
          },
          "[joint, start, stop]: that joint's angle reading freezes over [start, stop) s; "
          "joint -1 = none.")
      .vector<kJoints>("torque_limit", &Faults::torque_limit,
                       "Drive saturation per joint [N m]: the plant gets the clipped torque; "
                       "finite, 0 = none.")
      .finish();

  ConfigClass<PlantCfg> plant(m, "PlantConfig",
                              "Which plant, and how it integrates one sample "
                              "(docs/simulation.md).");
  py::class_<PlantCfg>& plant_cls = plant.choice(
          "kind", kPlantKinds,
          [](const PlantCfg& c) { return c.kind; }, [](PlantCfg& c, PlantKind v) { c.kind = v; },
          "analytic: the model of eq. (1); mujoco: the MuJoCo multibody plant "
          "(pip install 'deltaest[mujoco]').")
      .choice(
          "integrator",
          Choices<Integrator>{{"rk4", Integrator::kRk4},
                              {"dormand_prince", Integrator::kDormandPrince}},
          [](const PlantCfg& c) { return c.integrator; },
          [](PlantCfg& c, Integrator v) { c.integrator = v; },
          "dormand_prince (the default): adaptive 5(4) with error control; rk4: substeps equal "
          "RK4 steps (the baseline).")
      .integer("substeps", &PlantCfg::substeps, "RK4 steps per sample (RK4 only).")
      .number("tolerance", &PlantCfg::tolerance,
              "Local error bound per step (Dormand-Prince only).")
      .integer("max_steps", &PlantCfg::max_steps,
               "Step attempts allowed per sample (Dormand-Prince only).")
      .choice(
          "forearm",
          Choices<Forearm>{{"lumped", Forearm::kLumped}, {"uniform", Forearm::kUniform}},
          [](const PlantCfg& c) { return c.forearm; }, [](PlantCfg& c, Forearm v) { c.forearm = v; },
          "mujoco only: lumped (2/3 of m_b at the elbow, 1/3 at the platform, as eq. (1)) or "
          "uniform rods.")
      .integer("mujoco_substeps", &PlantCfg::mujoco_substeps, "mujoco only: RK4 steps per sample.")
      .flag("jdot", &PlantCfg::jdot,
            "mujoco only: keep the Jdot qdot term of the constraint acceleration (false: take "
            "it out, to measure its cost).")
      .number("constraint_timeconst", &PlantCfg::constraint_timeconst,
              "mujoco only: time constant of the constraint stabilisation [s]; 0 = two RK4 steps.")
      .finish();
  def_keys_of(plant_cls, kPlantKinds, kPlantFieldKinds,
              "The fields a plant of this kind reads, in order (substeps: RK4 only).");

  const Choices<int> compensate = {{"none", 0},     {"akf", 1},      {"lfdm", 2},
                                   {"amb", 3},      {"true", 4},     {"momentum", 5},
                                   {"eso", 6},      {"akf_model", 7}};
  ConfigClass<Sim>(m, "SimulationConfig",
                   "Everything one closed-loop experiment needs (docs/simulation.md).",
                   &validate_simulation)
      .number("duration", &Sim::duration, "Length of the run [s].")
      .number("dt", &Sim::dt, "Sample time T [s] of the whole loop.")
      .computed(
          "substeps", [](const Sim& c) -> py::object { return py::int_(c.plant.substeps); },
          [](Sim& c, const py::handle& v) {
            c.plant.substeps = static_cast<int>(to_integer(v, "substeps", INT_MIN, INT_MAX));
          },
          "RK4 steps per sample: plant.substeps, a top-level key of a scenario.")
      .integer("seed", &Sim::seed, "Seed of the sensor noise and (offset) of the fault draws.")
      .integer("record_every", &Sim::record_every,
               "Record every m-th sample (1: all); the metrics still take every sample.")
      .choice(
          "compensate", compensate,
          [](const Sim& c) { return c.compensate_true ? 4 : int(c.control.compensation); },
          [](Sim& c, int v) {
            c.compensate_true = v == 4;
            c.control.compensation = v == 4 ? Compensation::kNone : Compensation(v);
          },
          "none | akf | lfdm | amb | momentum | eso | akf_model, or true: the true disturbance "
          "(the ideal estimator).")
      .flag("akf_model_friction", &Sim::akf_model_friction,
            "The model-aided AKF predicts the [friction] model's torque (the plant's, known "
            "exactly) beside the rigid-body terms; false: the rigid-body terms only.")
      .nested("plant", &Sim::plant, "PlantConfig: how the plant integrates a sample.")
      .nested("robot", &Sim::robot, "DeltaParams of the plant, the robot that is simulated.")
      .optional(
          "model", &Sim::model, [](const Sim& c) { return c.robot; },
          "DeltaParams of the controller's model of the robot, None for the plant's own; a "
          "dict takes the plant's value for each key it leaves out.")
      .nested("friction", &Sim::friction, "FrictionParams of the plant.")
      .nested("control", &Sim::control, "ControlLoopConfig of the controller side.")
      .nested("sensors", &Sim::sensors, "SensorConfig.")
      .nested("drive", &Sim::drive, "DriveConfig: actuation delay, torque noise, payload change.")
      .nested("trajectory", &Sim::trajectory, "TrajectoryConfig of the desired motion.")
      .nested("faults", &Sim::faults, "FaultConfig: the faults injected into the run.")
      .finish();
}

}  // namespace

void bind_simulation(py::module_& m) {
  bind_configs(m);

  m.def("_simulate", &run, py::arg("config"),
        "Run one closed-loop experiment in C++; returns a dict of arrays. Use deltaest.simulate.");

  py::class_<ExternalPlant, PyExternalPlant> external(
      m, "ExternalPlant",
      "A plant that simulate() drives instead of the analytic one (docs/simulation.md, \"The "
      "multibody plant\"). Subclasses define set_state(theta, dtheta), step(tau), "
      "set_robot(params), sample(tau) -> (theta, dtheta, ddtheta, p, accel) and stats() -> "
      "(evaluations, steps, rejected).");
  external.def(py::init<>());
  def_init_diagnosis(external, "ExternalPlant", {});
  m.def("_simulate_external", &run_external, py::arg("config"), py::arg("plant"),
        "Run one closed-loop experiment in C++ on an ExternalPlant. Use deltaest.simulate.");

  using PdD = PdController<double>;
  py::class_<PdD> pd(m, "PdController",
                     "PD with filtered derivative, eq. (37), step-invariant at the sample time.");
  pd.def(py::init([](const Pd& config, const py::object& dt) {
           const double t = to_number(dt, "dt");
           raise_if_invalid(PdD::validate(config, t));
           return PdD(config, t);
         }),
         py::arg("config") = Pd(), py::kw_only(), py::arg("dt") = kPaperSampleTime);
  def_init_diagnosis(pd, "PdController",
                     {Param("config", Param::kPositional, instance_of<Pd>("config"),
                            py::type::of<Pd>()),
                      Param("dt", Param::kKeyword)});
  pd.def(
          "step",
          [](PdD& c, const py::object& e) {
            Vec3<double> tau;
            check(c.step(to_vec3(e, "e"), tau), "PdController.step", "e");
            return to_numpy(tau);
          },
          py::arg("e"), "One sample: tracking error e = theta_d - theta [rad] -> torque [N m].")
      .def("reset", &PdD::reset, "Back to rest: no derivative memory.")
      .def_property_readonly(
          "config", [](const PdD& c) { return c.config(); }, "A copy of the configuration.")
      .def_property_readonly("dt", &PdD::dt, "Sample time T [s].")
      .def("__repr__", [](const PdD& c) {
        return "PdController(" + repr_of(py::cast(c.config())) + ", dt=" + float_repr(c.dt()) +
               ")";
      });
  def_copy_and_pickle(
      pd,
      [](const PdD& c) {
        const auto s = c.state();
        return py::make_tuple(c.config(), c.dt(), to_numpy(s.d), to_numpy(s.e_prev), s.started);
      },
      [](const py::tuple& t) {
        PdD c(t[0].cast<Pd>(), t[1].cast<double>());
        typename PdD::State s;
        s.d = to_vec3(t[2], "d");
        s.e_prev = to_vec3(t[3], "e_prev");
        s.started = t[4].cast<bool>();
        check(c.restore(s), "restoring the controller state");
        return c;
      });

  m.def(
      "adaptive_gain",
      [](const py::object& e, const Gain& config) {
        return to_numpy(adaptive_gain(config, to_vec3(e, "e")));
      },
      py::arg("e"), py::arg("config") = Gain(),
      "Adaptive tuning gain lambda of eq. (35), within [k_t, 1].");
}

}  // namespace deltaest::python
