// bind_simulation.cpp — Python bindings of the closed-loop simulator and the controller pieces.
// `simulate(config: dict)` reads the nested scenario dictionary of docs/simulation.md (the same
// keys as deltaest.reference.simulation.simulate) and runs the whole loop in C++, GIL released.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstddef>
#include <string>
#include <utility>

#include "convert.hpp"
#include "deltaest/control/adaptive_gain.hpp"
#include "deltaest/control/pd_controller.hpp"
#include "deltaest/simulation/simulator.hpp"

namespace deltaest::python {

namespace {

py::dict section(const py::dict& cfg, const char* name) {
  if (!cfg.contains(name) || cfg[name].is_none()) return py::dict();
  if (!py::isinstance<py::dict>(cfg[name])) {
    throw py::value_error(std::string("config section '") + name + "' must be a dict");
  }
  return cfg[name].cast<py::dict>();
}

void read(const py::dict& d, const char* key, double& out) {
  if (d.contains(key)) {
    out = cast_or_raise<double>(d[key], key, "a number");
  }
}

/// A per-joint value: a number (same for every joint) or three numbers.
template <int N>
void read_vec(const py::dict& d, const char* key, Eigen::Matrix<double, N, 1>& out) {
  if (!d.contains(key)) return;
  const py::object v = d[key];
  if (py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)) {
    out.setConstant(cast_or_raise<double>(v, key, "a number"));
  } else {
    out = to_vector<N>(v, key);
  }
}

/// The scenario's names of the choices and robot parameters, for parse() and resolved().
constexpr std::pair<const char*, Compensation> kCompensations[] = {
    {"none", Compensation::kNone}, {"akf", Compensation::kAkf},
    {"lfdm", Compensation::kLfdm}, {"amb", Compensation::kAmb}};  // and "true": compensate_true
constexpr std::pair<const char*, Integrator> kIntegrators[] = {
    {"rk4", Integrator::kRk4}, {"dormand_prince", Integrator::kDormandPrince}};
constexpr std::pair<const char*, TrajectoryKind> kTrajectoryKinds[] = {
    {"paper", TrajectoryKind::kPaper}, {"circle", TrajectoryKind::kCircle},
    {"adept", TrajectoryKind::kAdept}};
constexpr std::pair<const char*, double DeltaParams<double>::*> kRobotKeys[] = {
    {"f", &DeltaParams<double>::f},   {"r", &DeltaParams<double>::r},
    {"la", &DeltaParams<double>::la}, {"lb", &DeltaParams<double>::lb},
    {"mp", &DeltaParams<double>::mp}, {"me", &DeltaParams<double>::me},
    {"mb", &DeltaParams<double>::mb}, {"ma", &DeltaParams<double>::ma},
    {"im", &DeltaParams<double>::im}, {"kg", &DeltaParams<double>::kg},
    {"g", &DeltaParams<double>::g}};

/// The value named `name` in `table`, or nullptr.
template <typename Enum, std::size_t N>
const Enum* find_named(const std::pair<const char*, Enum> (&table)[N], const std::string& name) {
  for (const auto& entry : table) {
    if (name == entry.first) return &entry.second;
  }
  return nullptr;
}

/// The name of `value` in `table`.
template <typename Enum, std::size_t N>
const char* name_of(const std::pair<const char*, Enum> (&table)[N], Enum value) {
  for (const auto& [name, v] : table) {
    if (v == value) return name;
  }
  return "?";
}

SimulationConfig<double> parse(const py::dict& cfg) {
  SimulationConfig<double> c;
  read(cfg, "duration", c.duration);
  read(cfg, "dt", c.dt);
  if (cfg.contains("substeps")) {
    c.plant.substeps = cast_or_raise<int>(cfg["substeps"], "substeps", "an integer");
  }
  const py::dict plant = section(cfg, "plant");
  if (plant.contains("integrator")) {
    const std::string name =
        cast_or_raise<std::string>(plant["integrator"], "plant.integrator", "a string");
    const Integrator* v = find_named(kIntegrators, name);
    if (!v) {
      throw py::value_error("plant.integrator must be one of rk4, dormand_prince; got '" + name +
                            "'");
    }
    c.plant.integrator = *v;
  }
  read(plant, "tolerance", c.plant.tolerance);
  if (plant.contains("max_steps")) {
    c.plant.max_steps = cast_or_raise<int>(plant["max_steps"], "plant.max_steps", "an integer");
  }
  if (cfg.contains("seed")) {
    c.seed = cast_or_raise<std::uint64_t>(cfg["seed"], "seed", "a non-negative integer");
  }
  const std::string comp = cfg.contains("compensate")
                               ? cast_or_raise<std::string>(cfg["compensate"], "compensate", "a string")
                               : "none";
  if (const Compensation* v = find_named(kCompensations, comp)) c.control.compensation = *v;
  else if (comp == "true") c.compensate_true = true;
  else throw py::value_error("compensate must be one of none, akf, lfdm, amb, true; got '" + comp + "'");

  const auto read_robot = [](const py::dict& sec, DeltaParams<double>& rp) {
    for (const auto& [key, member] : kRobotKeys) read(sec, key, rp.*member);
  };
  read_robot(section(cfg, "robot"), c.robot);
  if (cfg.contains("model")) {  // the controller's model: the plant's values unless given
    c.model = c.robot;
    read_robot(section(cfg, "model"), *c.model);
  }
  const py::dict fr = section(cfg, "friction");
  auto& fp = c.friction;
  read_vec<3>(fr, "gamma1", fp.gamma1);
  read_vec<3>(fr, "gamma2", fp.gamma2);
  read_vec<3>(fr, "gamma3", fp.gamma3);
  read_vec<3>(fr, "gamma4", fp.gamma4);
  read_vec<3>(fr, "gamma5", fp.gamma5);
  read_vec<3>(fr, "gamma6", fp.gamma6);

  const py::dict ctrl = section(cfg, "controller");
  read_vec<3>(ctrl, "kp", c.control.pd.kp);
  read_vec<3>(ctrl, "kd", c.control.pd.kd);
  read(ctrl, "n", c.control.pd.n);
  read_vec<3>(ctrl, "e_m", c.control.gain.e_m);
  read_vec<3>(ctrl, "k_t", c.control.gain.k_t);

  const py::dict akf = section(cfg, "akf");
  auto& ak = c.control.akf;
  read_vec<6>(akf, "r0", ak.r0);
  read_vec<9>(akf, "q0", ak.q0);
  read_vec<9>(akf, "p0", ak.p0);
  read_vec<9>(akf, "x0", ak.x0);
  read_vec<6>(akf, "e_bar0", ak.e_bar0);
  read_vec<9>(akf, "omega_bar0", ak.omega_bar0);
  read(akf, "n_r", ak.n_r);
  read(akf, "n_q", ak.n_q);
  if (akf.contains("adaptive")) {
    ak.adaptive = cast_or_raise<bool>(akf["adaptive"], "akf.adaptive", "true or false");
  }
  if (akf.contains("decoupled")) {
    c.control.akf_decoupled =
        cast_or_raise<bool>(akf["decoupled"], "akf.decoupled", "true or false");
  }

  read_vec<3>(section(cfg, "lfdm"), "sigma", c.control.lfdm.sigma);

  const py::dict sens = section(cfg, "sensors");
  read(sens, "velocity_noise_var", c.sensors.velocity_noise_var);
  read(sens, "accel_noise_var", c.sensors.accel_noise_var);
  if (sens.contains("encoder_counts")) {
    c.sensors.encoder_counts =
        cast_or_raise<int>(sens["encoder_counts"], "sensors.encoder_counts", "an integer");
  }
  read_vec<3>(sens, "accel_bias", c.sensors.accel_bias);

  const py::dict tr = section(cfg, "trajectory");
  const std::string kind = tr.contains("kind")
                               ? cast_or_raise<std::string>(tr["kind"], "trajectory.kind", "a string")
                               : "paper";
  const TrajectoryKind* k = find_named(kTrajectoryKinds, kind);
  if (!k) throw py::value_error("trajectory kind must be one of adept, circle, paper; got '" + kind + "'");
  auto& t = c.trajectory = TrajectoryConfig<double>::defaults(*k);
  read_vec<3>(tr, "center", t.center);
  for (auto [key, v] : {std::pair<const char*, double*>{"radius", &t.radius}, {"height", &t.height},
                        {"period", &t.period}, {"scale", &t.scale}, {"z_low", &t.z_low},
                        {"move_time", &t.move_time}, {"dwell", &t.dwell}}) {
    read(tr, key, *v);
  }
  if (tr.contains("start")) {
    const std::string start = cast_or_raise<std::string>(tr["start"], "trajectory.start", "a string");
    if (start != "home" && start != "trajectory") {
      throw py::value_error("trajectory start must be 'home' or 'trajectory', got '" + start + "'");
    }
    t.start_home = start == "home";
  }
  return c;
}

template <typename Derived>
py::list as_list(const Eigen::MatrixBase<Derived>& v) {
  py::list out;
  for (Eigen::Index i = 0; i < v.size(); ++i) out.append(v(i));
  return out;
}

py::dict robot_dict(const DeltaParams<double>& p) {
  py::dict d;
  for (const auto& [key, member] : kRobotKeys) d[key] = p.*member;
  return d;
}

/// The scenario dict with every value parse() resolved, defaults included (the inverse of
/// parse: parse(resolved(parse(cfg))) equals parse(cfg)). The trajectory section holds the keys
/// of its kind only, as the Python Scenario validator requires.
py::dict resolved(const SimulationConfig<double>& c) {
  py::dict d;
  d["duration"] = c.duration;
  d["dt"] = c.dt;
  d["substeps"] = c.plant.substeps;
  d["seed"] = c.seed;
  d["compensate"] = c.compensate_true ? "true" : name_of(kCompensations, c.control.compensation);
  d["plant"] = py::dict(py::arg("integrator") = name_of(kIntegrators, c.plant.integrator),
                        py::arg("tolerance") = c.plant.tolerance,
                        py::arg("max_steps") = c.plant.max_steps);
  d["robot"] = robot_dict(c.robot);
  if (c.model) d["model"] = robot_dict(*c.model);
  const auto& fp = c.friction;
  d["friction"] = py::dict(py::arg("gamma1") = as_list(fp.gamma1),
                           py::arg("gamma2") = as_list(fp.gamma2),
                           py::arg("gamma3") = as_list(fp.gamma3),
                           py::arg("gamma4") = as_list(fp.gamma4),
                           py::arg("gamma5") = as_list(fp.gamma5),
                           py::arg("gamma6") = as_list(fp.gamma6));
  const auto& ctrl = c.control;
  d["controller"] = py::dict(py::arg("kp") = as_list(ctrl.pd.kp), py::arg("kd") = as_list(ctrl.pd.kd),
                             py::arg("n") = ctrl.pd.n, py::arg("e_m") = as_list(ctrl.gain.e_m),
                             py::arg("k_t") = as_list(ctrl.gain.k_t));
  const auto& ak = ctrl.akf;
  d["akf"] = py::dict(py::arg("r0") = as_list(ak.r0), py::arg("q0") = as_list(ak.q0),
                      py::arg("p0") = as_list(ak.p0), py::arg("x0") = as_list(ak.x0),
                      py::arg("e_bar0") = as_list(ak.e_bar0),
                      py::arg("omega_bar0") = as_list(ak.omega_bar0), py::arg("n_r") = ak.n_r,
                      py::arg("n_q") = ak.n_q, py::arg("adaptive") = ak.adaptive,
                      py::arg("decoupled") = ctrl.akf_decoupled);
  d["lfdm"] = py::dict(py::arg("sigma") = as_list(ctrl.lfdm.sigma));
  const auto& sn = c.sensors;
  d["sensors"] = py::dict(py::arg("velocity_noise_var") = sn.velocity_noise_var,
                          py::arg("accel_noise_var") = sn.accel_noise_var,
                          py::arg("encoder_counts") = sn.encoder_counts,
                          py::arg("accel_bias") = as_list(sn.accel_bias));
  const auto& t = c.trajectory;
  py::dict tr;
  tr["kind"] = name_of(kTrajectoryKinds, t.kind);
  tr["start"] = t.start_home ? "home" : "trajectory";
  switch (t.kind) {
    case TrajectoryKind::kPaper:
      tr["center"] = as_list(t.center);
      tr["radius"] = t.radius;
      tr["height"] = t.height;
      tr["period"] = t.period;
      break;
    case TrajectoryKind::kCircle:
      tr["center"] = as_list(t.center);
      tr["radius"] = t.radius;
      tr["period"] = t.period;
      break;
    case TrajectoryKind::kAdept:
      tr["scale"] = t.scale;
      tr["z_low"] = t.z_low;
      tr["move_time"] = t.move_time;
      tr["dwell"] = t.dwell;
      break;
  }
  d["trajectory"] = tr;
  return d;
}

py::array_t<double> channel(const SimulationResult::Channel& c) {
  py::array_t<double> out({static_cast<py::ssize_t>(c.rows()), py::ssize_t(3)});
  std::copy(c.data(), c.data() + c.size(), out.mutable_data());
  return out;
}

}  // namespace

void bind_simulation(py::module_& m) {
  m.def(
      "_simulate",
      [](const py::dict& cfg) {
        const SimulationConfig<double> c = parse(cfg);
        SimulationResult r;
        {
          py::gil_scoped_release release;
          r = simulate(c);
        }
        py::dict out;
        py::array_t<double> t(static_cast<py::ssize_t>(r.t.size()));
        std::copy(r.t.data(), r.t.data() + r.t.size(), t.mutable_data());
        out["t"] = t;
        out["theta"] = channel(r.theta);
        out["theta_d"] = channel(r.theta_d);
        out["dtheta"] = channel(r.dtheta);
        out["tau"] = channel(r.tau);
        out["zeta"] = channel(r.zeta);
        out["zeta_hat_akf"] = channel(r.zeta_hat_akf);
        out["zeta_hat_lfdm"] = channel(r.zeta_hat_lfdm);
        out["zeta_hat_amb"] = channel(r.zeta_hat_amb);
        out["lam"] = channel(r.lam);
        out["p"] = channel(r.p);
        out["p_d"] = channel(r.p_d);
        out["plant_evaluations"] = r.plant_stats.evaluations;
        out["plant_steps"] = r.plant_stats.accepted;
        out["plant_rejected"] = r.plant_stats.rejected;
        return out;
      },
      py::arg("config"),
      "Run one closed-loop experiment in C++ from a scenario dict; returns a dict of arrays. "
      "Use deltaest.simulate, which also validates the keys.");

  m.def(
      "_resolve_scenario", [](const py::dict& cfg) { return resolved(parse(cfg)); },
      py::arg("config"),
      "The scenario dict with every value the C++ core uses, defaults included. Use "
      "deltaest.Scenario.resolved.");

  py::class_<PdController<double>>(m, "PdController",
                                   "PD with filtered derivative, eq. (37), step-invariant at dt.")
      .def(py::init([](py::object kp, py::object kd, double n, double dt) {
             PdConfig<double> c;
             py::dict d;
             d["kp"] = kp;
             d["kd"] = kd;
             read_vec<3>(d, "kp", c.kp);
             read_vec<3>(d, "kd", c.kd);
             c.n = n;
             return PdController<double>(c, dt);
           }),
           py::kw_only(), py::arg("kp") = 25.0, py::arg("kd") = 1.0, py::arg("n") = 100.0,
           py::arg("dt") = 1e-3)
      .def(
          "step",
          [](PdController<double>& pd, py::object e) {
            Vec3<double> tau;
            check(pd.step(to_vec3(e, "e"), tau), "PdController.step");
            return to_numpy(tau);
          },
          py::arg("e"), "One sample: tracking error e = theta_d - theta [rad] -> torque [N m].")
      .def("reset", &PdController<double>::reset);

  m.def(
      "adaptive_gain",
      [](py::object e, py::object e_m, py::object k_t) {
        AdaptiveGainConfig<double> c;
        py::dict d;
        d["e_m"] = e_m;
        d["k_t"] = k_t;
        read_vec<3>(d, "e_m", c.e_m);
        read_vec<3>(d, "k_t", c.k_t);
        if (const ConfigError err = c.validate(); !err.ok()) throw ConfigException(err);
        return to_numpy(adaptive_gain(c, to_vec3(e, "e")));
      },
      py::arg("e"), py::arg("e_m") = 1.0, py::arg("k_t") = 0.3,
      "Adaptive tuning gain lambda of eq. (35), within [k_t, 1].");
}

}  // namespace deltaest::python
