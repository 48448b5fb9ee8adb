// bind_estimation.cpp — Python bindings (double) of the disturbance estimators: AkfConfig, Akf,
// AkfDecoupled, Lfdm and Amb. Inputs pass through convert.hpp, so a wrong shape or a non-finite
// value raises ValueError naming the argument; a step whose status is not kOk raises ValueError
// with the reason. Either way the estimator's state is left as it was.
#include <pybind11/pybind11.h>

#include <string>

#include "convert.hpp"
#include "deltaest/format.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/model/delta_robot.hpp"

namespace deltaest::python {

namespace {

using AkfCfg = AkfConfig<double>;

/// A vector given as one number (used for every entry) or as an array-like of N numbers.
template <int N>
Eigen::Matrix<double, N, 1> per_entry(const py::handle& v, const char* name) {
  if (py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)) {
    return Eigen::Matrix<double, N, 1>::Constant(cast_or_raise<double>(v, name, "a number"));
  }
  return to_vector<N>(v, name);
}

std::string float_repr(double v) { return py::repr(py::float_(v)); }

/// "0.1" when every entry is equal, else "[a, b, ...]".
template <typename Derived>
std::string vector_repr(const Eigen::MatrixBase<Derived>& v) {
  if ((v.array() == v(0)).all()) return float_repr(v(0));
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + float_repr(v(i));
  return s + "]";
}

/// A read/write NumPy property for a fixed-size vector member of AkfConfig.
template <int N>
void def_vector(py::class_<AkfCfg>& cls, const char* name,
                Eigen::Matrix<double, N, 1> AkfCfg::*member, const char* doc) {
  cls.def_property(
      name, [member](const AkfCfg& c) { return to_numpy(c.*member); },
      [member, name](AkfCfg& c, const py::object& v) { c.*member = per_entry<N>(v, name); },
      doc);
}

template <typename Filter>
void bind_akf_like(py::module_& m, const char* name, const char* doc) {
  const std::string step_what = std::string(name) + ".step";
  const std::string predict_what = std::string(name) + ".predict";
  py::class_<Filter>(m, name, doc)
      .def(py::init([](const AkfCfg& c, const py::object& inertia, double dt) {
             const double i = inertia.is_none()
                                  ? DeltaRobot<double>().nominal_inertia()
                                  : cast_or_raise<double>(inertia, "inertia", "a number");
             return Filter(c, i, dt);
           }),
           py::arg("config") = AkfCfg(), py::kw_only(), py::arg("inertia") = py::none(),
           py::arg("dt") = kPaperSampleTime,
           "Builds the filter at the configuration's initial values for a robot of nominal "
           "inertia `inertia` [kg m^2] (None: the default robot's, 4.0258e-3) sampled every "
           "`dt` [s]. Raises ValueError naming the bad field when a value is invalid.")
      .def(
          "step",
          [step_what](Filter& f, const py::object& z, const py::object& u) {
            const MeasVec<double> zv = to_vector<kMeasurements>(z, "z");
            const Vec3<double> uv = to_vec3(u, "u");
            const Status s = f.step(zv, uv);
            const std::string hint = s == Status::kNumericalFailure
                                         ? short_window_warning(f.config())
                                         : std::string();
            check(s, hint.empty() ? step_what : step_what + " (" + hint + ")");
            return to_numpy(f.estimate());
          },
          py::arg("z"), py::arg("u"),
          "One sample, eqs. (9)-(25). z = [theta, dtheta] measured at t_k, shape (6,) "
          "[rad, rad/s]; u = the torque held over [t_(k-1), t_k], shape (3,) [N m]. Returns the "
          "disturbance estimate zeta_hat, shape (3,) [N m]. Raises ValueError (state unchanged) "
          "for a wrong shape, a non-finite input, or a failed factorisation of S.")
      .def(
          "predict",
          [predict_what](Filter& f, const py::object& u) {
            check(f.predict(to_vec3(u, "u")), predict_what);
            return to_numpy(f.estimate());
          },
          py::arg("u"),
          "A dropped sample: prediction only, eqs. (9)-(10); Q, R and the running means are "
          "unchanged. u = the torque held over the last interval, shape (3,) [N m]. Returns "
          "zeta_hat, shape (3,) [N m].")
      .def("reset", &Filter::reset, "Back to the configuration's initial values.")
      .def_property_readonly(
          "x", [](const Filter& f) { return to_numpy(f.x()); },
          "State estimate [theta (rad), dtheta (rad/s), zeta (N m)], shape (9,).")
      .def_property_readonly(
          "P", [](const Filter& f) { return to_numpy(f.P()); },
          "Estimation error covariance, shape (9, 9), symmetric.")
      .def_property_readonly(
          "Q",
          [](const Filter& f) { return to_numpy(StateMat<double>(f.q_diag().asDiagonal())); },
          "Process noise covariance carried to the next sample, |diag Q(k)| of eq. (23), as a "
          "diagonal matrix, shape (9, 9).")
      .def_property_readonly(
          "R",
          [](const Filter& f) { return to_numpy(MeasMat<double>(f.r_diag().asDiagonal())); },
          "Measurement noise covariance carried to the next sample, |diag R(k)| of eq. (25), as "
          "a diagonal matrix, shape (6, 6).")
      .def_property_readonly(
          "estimate", [](const Filter& f) { return to_numpy(f.estimate()); },
          "Current disturbance estimate zeta_hat = x[6:9], shape (3,) [N m].")
      .def_property_readonly(
          "config", [](const Filter& f) { return f.config(); },
          "A copy of the configuration the filter was built with.")
      .def_property_readonly("inertia", &Filter::inertia, "Nominal inertia I [kg m^2].")
      .def_property_readonly("dt", &Filter::dt, "Sampling time T [s].")
      .def("__repr__", [name](const Filter& f) {
        const AkfCfg& c = f.config();
        return std::string(name) + "(adaptive=" + (c.adaptive ? "True" : "False") +
               ", n_r=" + float_repr(c.n_r) + ", n_q=" + float_repr(c.n_q) +
               ", estimate=" + vector_repr(f.estimate()) + ")";
      });
}

}  // namespace

void bind_estimation(py::module_& m) {
  // ---- AkfConfig ----------------------------------------------------------------------------
  py::class_<AkfCfg> cfg(
      m, "AkfConfig",
      "Tuning and initial values of the AKF (defaults: paper Table 4); the filter takes the "
      "sample time and the nominal inertia beside it. r0, q0, p0 are the diagonals of R(0), "
      "Q(0), P(0); every vector may be given as one number, used for all its entries. The "
      "fields are validated here and again when a filter is built from them.");
  cfg.def(py::init([](const py::object& r0, const py::object& q0, const py::object& p0,
                      const py::object& x0, const py::object& e_bar0,
                      const py::object& omega_bar0, double n_r, double n_q, bool adaptive) {
            AkfCfg c;
            c.r0 = per_entry<kMeasurements>(r0, "r0");
            c.q0 = per_entry<kStates>(q0, "q0");
            c.p0 = per_entry<kStates>(p0, "p0");
            c.x0 = per_entry<kStates>(x0, "x0");
            c.e_bar0 = per_entry<kMeasurements>(e_bar0, "e_bar0");
            c.omega_bar0 = per_entry<kStates>(omega_bar0, "omega_bar0");
            c.n_r = n_r;
            c.n_q = n_q;
            c.adaptive = adaptive;
            if (const ConfigError e = c.validate(); !e.ok()) throw ConfigException(e);
            return c;
          }),
          py::kw_only(), py::arg("r0") = 0.1, py::arg("q0") = 0.001, py::arg("p0") = 100.0,
          py::arg("x0") = 0.0, py::arg("e_bar0") = 0.0, py::arg("omega_bar0") = 0.0,
          py::arg("n_r") = 1e6, py::arg("n_q") = 1e6, py::arg("adaptive") = true,
          "All arguments are keyword-only. Raises ValueError naming a bad field.")
      .def_readwrite("n_r", &AkfCfg::n_r, "N_R, memory of the R update, eqs. (12)-(15); > 1.")
      .def_readwrite("n_q", &AkfCfg::n_q, "N_Q, memory of the Q update, eqs. (12), (20)-(22); > 1.")
      .def_readwrite("adaptive", &AkfCfg::adaptive,
                     "Adapt Q and R (eqs. 12-25); False gives a plain Kalman filter.")
      .def(
          "validate", [](const AkfCfg& c) { return describe(c.validate()); },
          "Empty string when the fields are usable, otherwise a message naming the bad one.");
  def_vector<kMeasurements>(cfg, "r0", &AkfCfg::r0,
                            "diag R(0), shape (6,) [rad^2 x3, (rad/s)^2 x3]; > 0.");
  def_vector<kStates>(cfg, "q0", &AkfCfg::q0,
                      "diag Q(0), shape (9,) [rad^2, (rad/s)^2, (N m)^2, 3 each]; > 0.");
  def_vector<kStates>(cfg, "p0", &AkfCfg::p0, "diag P(0), shape (9,), units as q0; > 0.");
  def_vector<kStates>(cfg, "x0", &AkfCfg::x0,
                      "Initial state [theta, dtheta, zeta], shape (9,).");
  def_vector<kMeasurements>(cfg, "e_bar0", &AkfCfg::e_bar0,
                            "Initial mean innovation e_bar(0) of eq. (13), shape (6,).");
  def_vector<kStates>(cfg, "omega_bar0", &AkfCfg::omega_bar0,
                      "Initial mean state error omega_bar(0) of eq. (20), shape (9,).");
  cfg.def("__repr__", [](const AkfCfg& c) {
    return "AkfConfig(r0=" + vector_repr(c.r0) + ", q0=" + vector_repr(c.q0) + ", p0=" +
           vector_repr(c.p0) + ", x0=" + vector_repr(c.x0) + ", e_bar0=" + vector_repr(c.e_bar0) +
           ", omega_bar0=" + vector_repr(c.omega_bar0) + ", n_r=" + float_repr(c.n_r) +
           ", n_q=" + float_repr(c.n_q) + ", adaptive=" + (c.adaptive ? "True" : "False") + ")";
  });

  // ---- Akf, AkfDecoupled --------------------------------------------------------------------
  bind_akf_like<Akf<double>>(
      m, "Akf",
      "Adaptive Kalman filter of eqs. (6)-(25) on the extended state [theta, dtheta, zeta]; "
      "measurements z = [theta, dtheta], input u = tau.");
  bind_akf_like<AkfDecoupled<double>>(
      m, "AkfDecoupled",
      "Per-joint AKF: three independent 3-state filters with the same configuration, interface "
      "and state layout as Akf. An approximation: it drops the cross-joint entries of the "
      "innovation outer product of eq. (14), the only terms that couple the joints in Akf; with "
      "adaptive=False the two filters agree to rounding.");

  // ---- Lfdm ---------------------------------------------------------------------------------
  using LfdmD = Lfdm<double>;
  py::class_<LfdmD>(m, "Lfdm",
                    "Low-pass filtered dynamic model, eqs. (24)-(31): the filtered disturbance "
                    "zeta_f = Z[tau] - sigma I dtheta + sigma I Z[dtheta], Z(s) = sigma/(s + "
                    "sigma), discretised exactly (zero-order hold for tau, first-order hold for "
                    "dtheta). Needs no acceleration.")
      .def(py::init([](const py::object& sigma, double dt, const py::object& inertia) {
             LfdmConfig<double> c;
             c.sigma = per_entry<kJoints>(sigma, "sigma");
             const double i = inertia.is_none()
                                  ? DeltaRobot<double>().nominal_inertia()
                                  : cast_or_raise<double>(inertia, "inertia", "a number");
             return LfdmD(c, i, dt);
           }),
           py::arg("sigma") = 5.0, py::arg("dt") = 1e-3, py::arg("inertia") = py::none(),
           "sigma: filter constant(s) [1/s], one number or shape (3,); dt: sampling time T [s]; "
           "inertia: nominal inertia I [kg m^2], None for the default robot's. Raises ValueError "
           "naming a bad value.")
      .def(
          "step",
          [](LfdmD& f, const py::object& dtheta, const py::object& tau) {
            const Vec3<double> v = to_vec3(dtheta, "dtheta");
            const Vec3<double> t = to_vec3(tau, "tau");
            check(f.step(v, t), "Lfdm.step");
            return to_numpy(f.estimate());
          },
          py::arg("dtheta"), py::arg("tau"),
          "One sample: dtheta = joint velocity at t_k, shape (3,) [rad/s]; tau = the torque held "
          "over [t_(k-1), t_k], shape (3,) [N m]. Returns zeta_f = Z[zeta], shape (3,) [N m].")
      .def("reset", &LfdmD::reset, "Back to rest: filter states and previous velocity zero.")
      .def_property_readonly(
          "estimate", [](const LfdmD& f) { return to_numpy(f.estimate()); },
          "Filtered disturbance after the last step, shape (3,) [N m].")
      .def_property_readonly(
          "sigma", [](const LfdmD& f) { return to_numpy(f.config().sigma); },
          "Filter constants sigma, shape (3,) [1/s].")
      .def_property_readonly("dt", &LfdmD::dt, "Sampling time T [s].")
      .def_property_readonly("inertia", &LfdmD::inertia, "Nominal inertia I [kg m^2].")
      .def("__repr__", [](const LfdmD& f) {
        return "Lfdm(sigma=" + vector_repr(f.config().sigma) + ", dt=" + float_repr(f.dt()) +
               ", inertia=" + float_repr(f.inertia()) + ")";
      });

  // ---- Amb ----------------------------------------------------------------------------------
  using AmbD = Amb<double>;
  py::class_<AmbD>(m, "Amb",
                   "Acceleration-measurement-based estimate, eq. (33): zeta_hat = tau - I "
                   "J^-1 (a - Jdot dtheta), with a the measured platform acceleration and J, "
                   "Jdot from the robot model.")
      .def(py::init<const DeltaRobot<double>&>(), py::arg("robot"),
           "Keeps a copy of robot; I is robot.nominal_inertia.")
      .def(
          "step",
          [](AmbD& f, const py::object& theta, const py::object& dtheta, const py::object& accel,
             const py::object& tau) {
            const Vec3<double> th = to_vec3(theta, "theta");
            const Vec3<double> w = to_vec3(dtheta, "dtheta");
            const Vec3<double> a = to_vec3(accel, "accel");
            const Vec3<double> t = to_vec3(tau, "tau");
            check(f.step(th, w, a, t), "Amb.step");
            return to_numpy(f.estimate());
          },
          py::arg("theta"), py::arg("dtheta"), py::arg("accel"), py::arg("tau"),
          "One sample: joint angles [rad], joint velocities [rad/s], platform acceleration "
          "p_ddot in the base frame [m/s^2] and the torque [N m], each shape (3,). Returns "
          "zeta_hat, shape (3,) [N m]. Raises ValueError (estimate unchanged) at a singular or "
          "unreachable configuration.")
      .def("reset", &AmbD::reset, "Sets the estimate back to zero.")
      .def_property_readonly(
          "estimate", [](const AmbD& f) { return to_numpy(f.estimate()); },
          "Estimate after the last successful step, shape (3,) [N m].")
      .def_property_readonly(
          "robot", [](const AmbD& f) { return f.robot(); },
          "A copy of the robot model the estimator uses.")
      .def("__repr__", [](const AmbD& f) {
        return "Amb(estimate=" + vector_repr(f.estimate()) + ")";
      });
}

}  // namespace deltaest::python
