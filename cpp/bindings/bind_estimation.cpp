// bind_estimation.cpp — Python bindings of the disturbance estimators: AKF (full and decoupled),
// LFDM and AMB. Inputs are checked (shape, finiteness) and a non-kOk status raises ValueError;
// either way the estimator's state is left as it was.
#include <pybind11/pybind11.h>

#include "convert.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"

namespace deltaest::python {

namespace {

using AkfCfg = AkfConfig<double>;

/// A vector field given as one number (broadcast) or N numbers.
template <int N>
Eigen::Matrix<double, N, 1> per_entry(const py::handle& v, const char* name) {
  if (py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)) {
    return Eigen::Matrix<double, N, 1>::Constant(v.cast<double>());
  }
  return to_vector<N>(v, name);
}

template <typename Filter>
void bind_akf_like(py::module_& m, const char* name, const char* doc) {
  py::class_<Filter>(m, name, doc)
      .def(py::init<const AkfCfg&>(), py::arg("config") = AkfCfg())
      .def(
          "step",
          [](Filter& f, py::object z, py::object u) {
            const MeasVec<double> zv = to_vector<kMeasurements>(z, "z");
            check(f.step(zv, to_vec3(u, "u")), "AKF step");
            return to_numpy(f.estimate());
          },
          py::arg("z"), py::arg("u"),
          "One sample (eqs. 9-25): z = [theta, dtheta] (6,) measured, u = torque applied over the "
          "last interval (3,). Returns the disturbance estimate zeta_hat (3,) [N m].")
      .def(
          "predict",
          [](Filter& f, py::object u) {
            check(f.predict(to_vec3(u, "u")), "AKF predict");
            return to_numpy(f.estimate());
          },
          py::arg("u"), "A dropped sample: prediction only (eqs. 9-10).")
      .def("reset", &Filter::reset, "Back to the configured initial values.")
      .def_property_readonly("x", [](const Filter& f) { return to_numpy(f.x()); },
                             "State estimate [theta, dtheta, zeta] (9,).")
      .def_property_readonly("P", [](const Filter& f) { return to_numpy(f.P()); },
                             "Estimation error covariance (9, 9).")
      .def_property_readonly(
          "Q", [](const Filter& f) { return to_numpy(StateMat<double>(f.q_diag().asDiagonal())); },
          "Process noise covariance |diag Q(k)| (9, 9), eq. (23).")
      .def_property_readonly(
          "R", [](const Filter& f) { return to_numpy(MeasMat<double>(f.r_diag().asDiagonal())); },
          "Measurement noise covariance |diag R(k)| (6, 6), eq. (25).")
      .def_property_readonly("estimate", [](const Filter& f) { return to_numpy(f.estimate()); },
                             "Current disturbance estimate zeta_hat (3,) [N m].")
      .def_property_readonly("config", &Filter::config)
      .def("__repr__", [name](const Filter& f) {
        return std::string(name) + "(adaptive=" + (f.config().adaptive ? "True" : "False") + ")";
      });
}

}  // namespace

void bind_estimation(py::module_& m) {
  py::class_<AkfCfg>(m, "AkfConfig",
                     "AKF parameters and initial values (Table 4). Vectors are the diagonals of "
                     "R(0), Q(0), P(0); a single number is broadcast.")
      .def(py::init([](double dt, py::object inertia, py::object r0, py::object q0, py::object p0,
                       py::object x0, py::object e_bar0, py::object omega_bar0, double n_r,
                       double n_q, bool adaptive) {
             AkfCfg c;
             c.dt = dt;
             if (!inertia.is_none()) c.inertia = inertia.cast<double>();
             c.r0 = per_entry<kMeasurements>(r0, "r0");
             c.q0 = per_entry<kStates>(q0, "q0");
             c.p0 = per_entry<kStates>(p0, "p0");
             c.x0 = per_entry<kStates>(x0, "x0");
             c.e_bar0 = per_entry<kMeasurements>(e_bar0, "e_bar0");
             c.omega_bar0 = per_entry<kStates>(omega_bar0, "omega_bar0");
             c.n_r = n_r;
             c.n_q = n_q;
             c.adaptive = adaptive;
             if (const std::string why = c.validate(); !why.empty()) throw py::value_error(why);
             return c;
           }),
           py::kw_only(), py::arg("dt") = 1e-3, py::arg("inertia") = py::none(),
           py::arg("r0") = 0.1, py::arg("q0") = 0.001, py::arg("p0") = 100.0,
           py::arg("x0") = 0.0, py::arg("e_bar0") = 0.0, py::arg("omega_bar0") = 0.0,
           py::arg("n_r") = 1e6, py::arg("n_q") = 1e6, py::arg("adaptive") = true)
      .def_readonly("dt", &AkfCfg::dt, "sample time T [s]")
      .def_readonly("inertia", &AkfCfg::inertia, "nominal inertia I of eq. (2) [kg m^2]")
      .def_property_readonly("r0", [](const AkfCfg& c) { return to_numpy(c.r0); })
      .def_property_readonly("q0", [](const AkfCfg& c) { return to_numpy(c.q0); })
      .def_property_readonly("p0", [](const AkfCfg& c) { return to_numpy(c.p0); })
      .def_property_readonly("x0", [](const AkfCfg& c) { return to_numpy(c.x0); })
      .def_property_readonly("e_bar0", [](const AkfCfg& c) { return to_numpy(c.e_bar0); })
      .def_property_readonly("omega_bar0", [](const AkfCfg& c) { return to_numpy(c.omega_bar0); })
      .def_readonly("n_r", &AkfCfg::n_r, "R window N_R")
      .def_readonly("n_q", &AkfCfg::n_q, "Q window N_Q")
      .def_readonly("adaptive", &AkfCfg::adaptive, "adapt Q and R (eqs. 12-25)")
      .def("__repr__", [](const AkfCfg& c) {
        return "AkfConfig(dt=" + std::to_string(c.dt) + ", n_r=" + std::to_string(c.n_r) +
               ", n_q=" + std::to_string(c.n_q) + ", adaptive=" + (c.adaptive ? "True" : "False") +
               ")";
      });

  bind_akf_like<Akf<double>>(m, "Akf",
                             "Adaptive Kalman filter on the 9-state model [theta, dtheta, zeta], "
                             "eqs. (6)-(25).");
  bind_akf_like<AkfDecoupled<double>>(
      m, "AkfDecoupled",
      "Per-joint AKF (three 3-state filters): an approximation of Akf that drops the cross-joint "
      "terms of the innovation outer products.");

  py::class_<Lfdm<double>>(m, "Lfdm",
                           "Low-pass filtered dynamic model, eqs. (24)-(31) with the corrected "
                           "sign: zeta_f = Z[tau] - sigma I dtheta + sigma I Z[dtheta].")
      .def(py::init([](py::object sigma, double dt, py::object inertia) {
             LfdmConfig<double> c;
             c.sigma = per_entry<kJoints>(sigma, "sigma");
             c.dt = dt;
             if (!inertia.is_none()) c.inertia = inertia.cast<double>();
             if (const std::string why = c.validate(); !why.empty()) throw py::value_error(why);
             return Lfdm<double>(c);
           }),
           py::arg("sigma") = 5.0, py::arg("dt") = 1e-3, py::arg("inertia") = py::none())
      .def(
          "step",
          [](Lfdm<double>& f, py::object dtheta, py::object tau) {
            check(f.step(to_vec3(dtheta, "dtheta"), to_vec3(tau, "tau")), "LFDM step");
            return to_numpy(f.estimate());
          },
          py::arg("dtheta"), py::arg("tau"),
          "One sample: measured joint velocity and the torque applied over the last interval. "
          "Returns the filtered disturbance Z[zeta] (3,) [N m].")
      .def("reset", &Lfdm<double>::reset)
      .def_property_readonly("estimate", [](const Lfdm<double>& f) { return to_numpy(f.estimate()); });

  py::class_<Amb<double>>(m, "Amb",
                          "Acceleration-measurement-based estimate, eq. (33): "
                          "zeta = tau - I J^-1 (a - Jdot dtheta).")
      .def(py::init<const DeltaRobot<double>&>(), py::arg("robot"))
      .def(
          "step",
          [](Amb<double>& f, py::object theta, py::object dtheta, py::object accel, py::object tau) {
            check(f.step(to_vec3(theta, "theta"), to_vec3(dtheta, "dtheta"),
                         to_vec3(accel, "accel"), to_vec3(tau, "tau")),
                  "AMB step");
            return to_numpy(f.estimate());
          },
          py::arg("theta"), py::arg("dtheta"), py::arg("accel"), py::arg("tau"),
          "One sample: joint angles, velocities, platform acceleration (base frame, gravity "
          "removed) and the applied torque. Returns zeta_hat (3,) [N m].")
      .def("reset", &Amb<double>::reset)
      .def_property_readonly("estimate", [](const Amb<double>& f) { return to_numpy(f.estimate()); });
}

}  // namespace deltaest::python
