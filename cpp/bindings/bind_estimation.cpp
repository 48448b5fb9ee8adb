// bind_estimation.cpp — Python bindings (double) of the disturbance estimators: AkfConfig,
// LfdmConfig, Akf, AkfDecoupled, Lfdm and Amb. Inputs pass through convert.hpp, so a wrong shape
// or a non-finite value raises deltaest.Error naming the argument; a step whose status is not kOk
// raises deltaest.Error with the reason and the status. Either way the estimator's state is left
// as it was. Each estimator pickles and copies with its whole state (state()/restore()).
#include <pybind11/pybind11.h>

#include <string>

#include "config_class.hpp"
#include "convert.hpp"
#include "estimator_args.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/model/delta_robot.hpp"

namespace deltaest::python {

namespace {

using AkfCfg = AkfConfig<double>;
using LfdmCfg = LfdmConfig<double>;
using Robot = DeltaRobot<double>;

template <typename Filter>
py::tuple akf_state(const Filter& f) {
  return akf_state_tuple(f.state());
}

template <typename Filter>
void akf_restore(Filter& f, const py::tuple& t) {
  check(f.restore(akf_state_from(t)), "restoring the filter state");
}

template <typename Filter>
void bind_akf_like(py::module_& m, const char* name, const char* doc) {
  const std::string step_what = std::string(name) + ".step";
  const std::string predict_what = std::string(name) + ".predict";
  py::class_<Filter> cls(m, name, doc);
  cls.def(py::init([](const AkfCfg& config, const py::object& robot, const py::object& inertia,
                      const py::object& dt) {
            const double i = inertia_of(robot, inertia), t = to_number(dt, "dt");
            raise_if_invalid(Filter::validate(config, i, t));
            return Filter(config, i, t);
          }),
          py::arg("config") = AkfCfg(), py::kw_only(), py::arg("robot") = py::none(),
          py::arg("inertia") = py::none(), py::arg("dt") = kPaperSampleTime,
          "Builds the filter at the configuration's initial values. The nominal inertia I comes "
          "from robot= (a DeltaRobot), or inertia= for a robot that is not a Delta, else from "
          "the Table 2 robot; dt is the sample time T [s]. Raises deltaest.Error naming a bad "
          "field.")
      .def(
          "step",
          [step_what](Filter& f, const py::object& z, const py::object& u) {
            const MeasVec<double> zv = to_vector<kMeasurements>(z, "z");
            const Vec3<double> uv = to_vec3(u, "u");
            check(f.step(zv, uv), step_what);
            return to_numpy(f.estimate());
          },
          py::arg("z"), py::arg("u"),
          "One sample, eqs. (9)-(23), (23R). z = [theta, dtheta] measured at t_k, shape (6,) "
          "[rad, rad/s]; u = the torque held over [t_(k-1), t_k], shape (3,) [N m]. Returns the "
          "disturbance estimate zeta_hat, shape (3,) [N m]. Raises deltaest.Error (state "
          "unchanged) for a wrong shape, a non-finite input, or a failed factorisation of S.")
      .def(
          "predict",
          [predict_what](Filter& f, const py::object& u) {
            check(f.predict(to_vec3(u, "u")), predict_what, "u");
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
          "Measurement noise covariance carried to the next sample, |diag R(k)| of eq. (23R), as "
          "a diagonal matrix, shape (6, 6).")
      .def_property_readonly(
          "e_bar", [](const Filter& f) { return to_numpy(f.e_bar()); },
          "Running mean innovation e_bar(k) of eq. (13), shape (6,).")
      .def_property_readonly(
          "omega_bar", [](const Filter& f) { return to_numpy(f.omega_bar()); },
          "Running mean state error omega_bar(k) of eq. (20), shape (9,).")
      .def_property_readonly(
          "estimate", [](const Filter& f) { return to_numpy(f.estimate()); },
          "Current disturbance estimate zeta_hat = x[6:9], shape (3,) [N m].")
      .def_property_readonly(
          "config", [](const Filter& f) { return f.config(); },
          "A copy of the configuration the filter was built with.")
      .def_property_readonly("inertia", &Filter::inertia, "Nominal inertia I [kg m^2].")
      .def_property_readonly("dt", &Filter::dt, "Sample time T [s].")
      .def_property_readonly(
          "guarded_samples", &Filter::guarded_samples,
          "Number of accepted steps since construction or reset() in which eq. (14)'s R(k) was "
          "not positive definite, so that the step used the safeguard's biased estimate "
          "alpha1 R(k-1) + (e - e_bar)(e - e_bar)^T/(N_R - 1) instead (docs/estimators.md, "
          "Numerics). A diagnostic, not part of the state: a copy or an unpickled filter "
          "counts from 0.")
      .def("__repr__", [name](const Filter& f) {
        return std::string(name) + "(" + repr_of(py::cast(f.config())) +
               ", inertia=" + float_repr(f.inertia()) + ", dt=" + float_repr(f.dt()) + ")";
      });
  def_copy_and_pickle(
      cls,
      [](const Filter& f) {
        return py::make_tuple(f.config(), f.inertia(), f.dt(), akf_state(f));
      },
      [](const py::tuple& t) {
        Filter f(t[0].cast<AkfCfg>(), t[1].cast<double>(), t[2].cast<double>());
        akf_restore(f, t[3].cast<py::tuple>());
        return f;
      });
}

void bind_configs(py::module_& m) {
  ConfigClass<AkfCfg>(
      m, "AkfConfig",
      "Tuning and initial values of the AKF (defaults: paper Table 4). r0, q0, p0 are the "
      "diagonals of R(0), Q(0), P(0); every vector may be given as one number, used for all its "
      "entries. The nominal inertia and the sample time are the filter's, not the tuning's.")
      .vector<kMeasurements>("r0", &AkfCfg::r0,
                             "diag R(0), shape (6,) [rad^2 x3, (rad/s)^2 x3]; > 0.")
      .vector<kStates>("q0", &AkfCfg::q0,
                       "diag Q(0), shape (9,) [rad^2, (rad/s)^2, (N m)^2, 3 each]; > 0.")
      .vector<kStates>("p0", &AkfCfg::p0, "diag P(0), shape (9,), units as q0; > 0.")
      .vector<kStates>("x0", &AkfCfg::x0, "Initial state [theta, dtheta, zeta], shape (9,).")
      .vector<kMeasurements>("e_bar0", &AkfCfg::e_bar0,
                             "Initial mean innovation e_bar(0) of eq. (13), shape (6,).")
      .vector<kStates>("omega_bar0", &AkfCfg::omega_bar0,
                       "Initial mean state error omega_bar(0) of eq. (20), shape (9,).")
      .number("n_r", &AkfCfg::n_r, "N_R, memory of the R update, eqs. (12)-(15); > 1.")
      .number("n_q", &AkfCfg::n_q, "N_Q, memory of the Q update, eqs. (12), (20)-(22); > 1.")
      .flag("adaptive", &AkfCfg::adaptive,
            "Adapt Q and R (eqs. 12-25); False gives a plain Kalman filter.")
      .finish();

  ConfigClass<LfdmCfg>(m, "LfdmConfig", "Tuning of the LFDM (default: section 6.1).")
      .vector<kJoints>("sigma", &LfdmCfg::sigma,
                       "Filter constants sigma of eq. (25) [1/s], one number or shape (3,).")
      .finish();
}

}  // namespace

void bind_estimation(py::module_& m) {
  bind_configs(m);

  bind_akf_like<Akf<double>>(
      m, "Akf",
      "Adaptive Kalman filter of eqs. (6)-(23), (23R) on the extended state [theta, dtheta, zeta]; "
      "measurements z = [theta, dtheta], input u = tau.");
  bind_akf_like<AkfDecoupled<double>>(
      m, "AkfDecoupled",
      "Per-joint AKF: three independent 3-state filters with the same configuration, interface "
      "and state layout as Akf. An approximation: it drops the cross-joint entries of the "
      "innovation outer product of eq. (14), the only terms that couple the joints in Akf; with "
      "adaptive=False the two filters agree to rounding.");

  // ---- Lfdm ---------------------------------------------------------------------------------
  using LfdmD = Lfdm<double>;
  py::class_<LfdmD> lfdm(m, "Lfdm",
                         "Low-pass filtered dynamic model, eqs. (24)-(31): the filtered "
                         "disturbance zeta_f = Z[tau] - sigma I dtheta + sigma I Z[dtheta], "
                         "Z(s) = sigma/(s + sigma), discretised exactly (zero-order hold for tau, "
                         "first-order hold for dtheta). Needs no acceleration.");
  lfdm.def(py::init([](const py::object& sigma, const py::object& robot,
                       const py::object& inertia, const py::object& dt) {
             LfdmCfg c;
             c.sigma = per_entry<kJoints>(sigma, "sigma");
             const double i = inertia_of(robot, inertia), t = to_number(dt, "dt");
             raise_if_invalid(LfdmD::validate(c, i, t));
             return LfdmD(c, i, t);
           }),
           py::arg("sigma") = LfdmCfg().sigma(0), py::kw_only(), py::arg("robot") = py::none(),
           py::arg("inertia") = py::none(), py::arg("dt") = kPaperSampleTime,
           "sigma: filter constant(s) [1/s], one number or shape (3,); the nominal inertia I "
           "from robot= (a DeltaRobot), or inertia= for a robot that is not a Delta, else from "
           "the Table 2 robot; dt: sample time T [s]. Raises deltaest.Error naming a bad value.")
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
      .def_property_readonly(
          "config", [](const LfdmD& f) { return f.config(); }, "A copy of the configuration.")
      .def_property_readonly("dt", &LfdmD::dt, "Sample time T [s].")
      .def_property_readonly("inertia", &LfdmD::inertia, "Nominal inertia I [kg m^2].")
      .def("__repr__", [](const LfdmD& f) {
        return "Lfdm(sigma=" + vector_repr(f.config().sigma) + ", inertia=" +
               float_repr(f.inertia()) + ", dt=" + float_repr(f.dt()) + ")";
      });
  def_copy_and_pickle(
      lfdm,
      [](const LfdmD& f) {
        const auto s = f.state();
        return py::make_tuple(f.config(), f.inertia(), f.dt(), to_numpy(s.y_tau),
                              to_numpy(s.y_v), to_numpy(s.v_prev), to_numpy(s.estimate));
      },
      [](const py::tuple& t) {
        LfdmD f(t[0].cast<LfdmCfg>(), t[1].cast<double>(), t[2].cast<double>());
        typename LfdmD::State s;
        s.y_tau = from_numpy<Vec3<double>>(t[3], "y_tau");
        s.y_v = from_numpy<Vec3<double>>(t[4], "y_v");
        s.v_prev = from_numpy<Vec3<double>>(t[5], "v_prev");
        s.estimate = from_numpy<Vec3<double>>(t[6], "estimate");
        check(f.restore(s), "restoring the LFDM state");
        return f;
      });

  // ---- Amb ----------------------------------------------------------------------------------
  using AmbD = Amb<double>;
  py::class_<AmbD> amb(m, "Amb",
                       "Acceleration-measurement-based estimate, eq. (33): zeta_hat = tau - I "
                       "J^-1 (a - Jdot dtheta), with a the measured platform acceleration and J, "
                       "Jdot from the robot model.");
  amb.def(py::init<const Robot&>(), py::arg("robot"),
          "Keeps a copy of robot; I is robot.nominal_inertia.")
      .def(
          "step",
          [](AmbD& f, const py::object& theta, const py::object& dtheta, const py::object& accel,
             const py::object& tau) {
            const Vec3<double> th = to_vec3(theta, "theta");
            const Vec3<double> w = to_vec3(dtheta, "dtheta");
            const Vec3<double> a = to_vec3(accel, "accel");
            const Vec3<double> t = to_vec3(tau, "tau");
            check(f.step(th, w, a, t), "Amb.step", "theta");
            return to_numpy(f.estimate());
          },
          py::arg("theta"), py::arg("dtheta"), py::arg("accel"), py::arg("tau"),
          "One sample: joint angles [rad], joint velocities [rad/s], platform acceleration "
          "p_ddot in the base frame [m/s^2] and the torque [N m], each shape (3,). Returns "
          "zeta_hat, shape (3,) [N m]. Raises deltaest.Error (estimate unchanged) at a singular "
          "or unreachable configuration.")
      .def("reset", &AmbD::reset, "Sets the estimate back to zero.")
      .def_property_readonly(
          "estimate", [](const AmbD& f) { return to_numpy(f.estimate()); },
          "Estimate after the last successful step, shape (3,) [N m].")
      .def_property_readonly(
          "robot", [](const AmbD& f) { return f.robot(); },
          "A copy of the robot model the estimator uses.")
      .def_property_readonly(
          "inertia", [](const AmbD& f) { return f.robot().nominal_inertia(); },
          "Nominal inertia I of the robot [kg m^2].")
      .def("__repr__", [](const AmbD& f) {
        return "Amb(" + repr_of(py::cast(f.robot())) + ")";
      });
  def_copy_and_pickle(
      amb,
      [](const AmbD& f) { return py::make_tuple(f.robot(), to_numpy(f.state().estimate)); },
      [](const py::tuple& t) {
        AmbD f(t[0].cast<Robot>());
        typename AmbD::State s;
        s.estimate = from_numpy<Vec3<double>>(t[1], "estimate");
        check(f.restore(s), "restoring the AMB state");
        return f;
      });
}

}  // namespace deltaest::python
