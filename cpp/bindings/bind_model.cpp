// bind_model.cpp — Python bindings of the robot model: parameters, kinematics, dynamics, friction.
#include <pybind11/pybind11.h>

#include "convert.hpp"
#include "deltaest/format.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"

namespace deltaest::python {

using Robot = DeltaRobot<double>;

namespace {

std::string fields_repr(const char* name,
                        std::initializer_list<std::pair<const char*, double>> fs) {
  std::string s = std::string(name) + "(";
  bool first = true;
  for (const auto& [k, v] : fs) {
    s += (first ? "" : ", ") + std::string(k) + "=" + std::string(py::repr(py::float_(v)));
    first = false;
  }
  return s + ")";
}

}  // namespace

void bind_model(py::module_& m) {
  using Params = DeltaParams<double>;
  py::class_<Params>(m, "DeltaParams",
                     "Geometry and masses of the Delta robot (SI units). Defaults: paper Table 2.")
      .def(py::init([](double f, double r, double la, double lb, double mp, double me, double mb,
                       double ma, double im, double kg, double g) {
             return Params{f, r, la, lb, mp, me, mb, ma, im, kg, g};
           }),
           py::kw_only(), py::arg("f") = 0.1, py::arg("r") = 0.055, py::arg("la") = 0.18,
           py::arg("lb") = 0.435, py::arg("mp") = 0.196, py::arg("me") = 0.024,
           py::arg("mb") = 0.055, py::arg("ma") = 0.190, py::arg("im") = 81.6e-3,
           py::arg("kg") = 0.01, py::arg("g") = 9.8)
      .def_readwrite("f", &Params::f, "radius of the fixed platform [m]")
      .def_readwrite("r", &Params::r, "radius of the moving platform [m]")
      .def_readwrite("la", &Params::la, "length of link a (arm) [m]")
      .def_readwrite("lb", &Params::lb, "length of link b (forearm) [m]")
      .def_readwrite("mp", &Params::mp, "mass of the moving platform [kg]")
      .def_readwrite("me", &Params::me, "elbow mass [kg]")
      .def_readwrite("mb", &Params::mb, "mass of link b [kg]")
      .def_readwrite("ma", &Params::ma, "mass of link a [kg]")
      .def_readwrite("im", &Params::im, "actuator inertia [kg m^2]")
      .def_readwrite("kg", &Params::kg, "gear ratio constant [-]")
      .def_readwrite("g", &Params::g, "gravity acceleration [m/s^2]")
      .def(
          "validate", [](const Params& p) { return describe(p.validate()); },
          "Empty string when valid, otherwise what is wrong.")
      .def("__repr__", [](const Params& p) {
        return fields_repr("DeltaParams", {{"f", p.f}, {"r", p.r}, {"la", p.la},
                                                   {"lb", p.lb}, {"mp", p.mp}, {"me", p.me},
                                                   {"mb", p.mb}, {"ma", p.ma}, {"im", p.im},
                                                   {"kg", p.kg}, {"g", p.g}});
      });

  using FParams = FrictionParams<double>;
  py::class_<FParams>(m, "FrictionParams",
                      "Joint friction coefficients of eq. (36), one per joint. Defaults: Table 3.")
      .def(py::init([](py::object g1, py::object g2, py::object g3, py::object g4, py::object g5,
                       py::object g6) {
             FParams p;
             if (!g1.is_none()) p.gamma1 = to_vec3(g1, "gamma1");
             if (!g2.is_none()) p.gamma2 = to_vec3(g2, "gamma2");
             if (!g3.is_none()) p.gamma3 = to_vec3(g3, "gamma3");
             if (!g4.is_none()) p.gamma4 = to_vec3(g4, "gamma4");
             if (!g5.is_none()) p.gamma5 = to_vec3(g5, "gamma5");
             if (!g6.is_none()) p.gamma6 = to_vec3(g6, "gamma6");
             return p;
           }),
           py::kw_only(), py::arg("gamma1") = py::none(), py::arg("gamma2") = py::none(),
           py::arg("gamma3") = py::none(), py::arg("gamma4") = py::none(),
           py::arg("gamma5") = py::none(), py::arg("gamma6") = py::none())
#define DELTAEST_FRICTION_FIELD(name)                                                       \
  def_property(                                                                             \
      #name, [](const FParams& p) { return to_numpy(p.name); },                             \
      [](FParams& p, py::object v) { p.name = to_vec3(v, #name); })
      .DELTAEST_FRICTION_FIELD(gamma1)
      .DELTAEST_FRICTION_FIELD(gamma2)
      .DELTAEST_FRICTION_FIELD(gamma3)
      .DELTAEST_FRICTION_FIELD(gamma4)
      .DELTAEST_FRICTION_FIELD(gamma5)
      .DELTAEST_FRICTION_FIELD(gamma6)
#undef DELTAEST_FRICTION_FIELD
      .def(
          "validate", [](const FParams& p) { return describe(p.validate()); },
          "Empty string when valid, otherwise what is wrong.");

  py::class_<Friction<double>>(m, "Friction", "Joint friction torque of eq. (36).")
      .def(py::init<const FParams&>(), py::arg("params") = FParams())
      .def_property_readonly("params", &Friction<double>::params)
      .def(
          "torque",
          [](const Friction<double>& f, py::object dtheta) {
            return to_numpy(f.torque(to_vec3(dtheta, "dtheta")));
          },
          py::arg("dtheta"), "Friction torque [N m] at joint velocity dtheta [rad/s].");

  py::class_<Robot>(m, "DeltaRobot",
                    "The 3-DoF Delta robot model: closed-form kinematics and the dynamics of "
                    "eq. (1). Conventions: docs/conventions.md.")
      .def(py::init<const Params&>(), py::arg("params") = Params())
      .def_property_readonly("params", &Robot::params)
      .def_property_readonly("nominal_inertia", &Robot::nominal_inertia,
                             "Constant nominal arm inertia I of eq. (2) [kg m^2].")
      .def(
          "ik",
          [](const Robot& r, py::object p) {
            const Vec3<double> pv = to_vec3(p, "p");
            Vec3<double> theta;
            check(r.ik(pv, theta), "ik at p = " + std::string(py::repr(to_numpy(pv))));
            return to_numpy(theta);
          },
          py::arg("p"), "Inverse kinematics: platform position p [m] -> joint angles [rad].")
      .def(
          "fk",
          [](const Robot& r, py::object theta) {
            const Vec3<double> t = to_vec3(theta, "theta");
            Vec3<double> p;
            check(r.fk(t, p), "fk at theta = " + std::string(py::repr(to_numpy(t))));
            return to_numpy(p);
          },
          py::arg("theta"), "Forward kinematics: joint angles [rad] -> platform position [m].")
      .def(
          "jacobian",
          [](const Robot& r, py::object theta) {
            Mat3<double> J;
            check(r.jacobian(to_vec3(theta, "theta"), J), "jacobian");
            return to_numpy(J);
          },
          py::arg("theta"), "Jacobian J with p_dot = J theta_dot [m/rad].")
      .def(
          "jacobian_dot",
          [](const Robot& r, py::object theta, py::object dtheta) {
            Mat3<double> Jd;
            check(r.jacobian_dot(to_vec3(theta, "theta"), to_vec3(dtheta, "dtheta"), Jd),
                  "jacobian_dot");
            return to_numpy(Jd);
          },
          py::arg("theta"), py::arg("dtheta"), "Closed-form time derivative of the Jacobian.")
      .def(
          "mass_matrix",
          [](const Robot& r, py::object theta) {
            Mat3<double> M;
            check(r.mass_matrix(to_vec3(theta, "theta"), M), "mass_matrix");
            return to_numpy(M);
          },
          py::arg("theta"), "Inertia matrix M(theta) [kg m^2].")
      .def(
          "coriolis",
          [](const Robot& r, py::object theta, py::object dtheta) {
            Mat3<double> C;
            check(r.coriolis(to_vec3(theta, "theta"), to_vec3(dtheta, "dtheta"), C), "coriolis");
            return to_numpy(C);
          },
          py::arg("theta"), py::arg("dtheta"),
          "Coriolis/centrifugal matrix C(theta, dtheta); the torque is C @ dtheta.")
      .def(
          "gravity",
          [](const Robot& r, py::object theta) {
            Vec3<double> G;
            check(r.gravity(to_vec3(theta, "theta"), G), "gravity");
            return to_numpy(G);
          },
          py::arg("theta"), "Gravity torque G(theta) [N m].")
      .def(
          "forward_dynamics",
          [](const Robot& r, py::object theta, py::object dtheta, py::object tau,
             const Friction<double>* friction) {
            const Vec3<double> t = to_vec3(theta, "theta"), dt = to_vec3(dtheta, "dtheta"),
                               u = to_vec3(tau, "tau");
            Vec3<double> dd;
            KinematicsData<double> kin;
            check(r.forward_dynamics(t, dt, u, friction, dd, kin), "forward_dynamics");
            return to_numpy(dd);
          },
          py::arg("theta"), py::arg("dtheta"), py::arg("tau"), py::arg("friction") = nullptr,
          "Joint accelerations [rad/s^2] under torque tau; friction-free unless a Friction "
          "is given.")
      .def("__repr__", [](const Robot& r) {
        return "DeltaRobot(" + std::string(py::repr(py::cast(r.params()))) + ")";
      });
}

}  // namespace deltaest::python
