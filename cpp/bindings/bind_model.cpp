// bind_model.cpp — Python bindings of the robot model: parameters, kinematics, dynamics, friction.
#include <pybind11/pybind11.h>

#include "config_class.hpp"
#include "convert.hpp"
#include "signature.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"

namespace deltaest::python {

using Robot = DeltaRobot<double>;

void bind_model(py::module_& m) {
  using Params = DeltaParams<double>;
  ConfigClass<Params>(m, "DeltaParams",
                      "Geometry and masses of the Delta robot (SI units). Defaults: paper Table 2.")
      .number("f", &Params::f, "radius of the fixed platform [m]")
      .number("r", &Params::r, "radius of the moving platform [m]")
      .number("la", &Params::la, "length of link a (arm) [m]")
      .number("lb", &Params::lb, "length of link b (forearm) [m]")
      .number("mp", &Params::mp, "mass of the moving platform [kg]")
      .number("me", &Params::me, "elbow mass [kg]")
      .number("mb", &Params::mb, "mass of link b [kg]")
      .number("ma", &Params::ma, "mass of link a [kg]")
      .number("im", &Params::im, "actuator inertia [kg m^2]")
      .number("kg", &Params::kg, "gear ratio constant [-]")
      .number("g", &Params::g, "gravity acceleration [m/s^2]")
      .finish();

  using FParams = FrictionParams<double>;
  ConfigClass<FParams>(m, "FrictionParams",
                       "Joint friction coefficients of eq. (36), one per joint (one number or "
                       "three). Defaults: Table 3.")
      .vector("gamma1", &FParams::gamma1, "Stribeck amplitude [N m], shape (3,)")
      .vector("gamma2", &FParams::gamma2, "[s/rad], shape (3,)")
      .vector("gamma3", &FParams::gamma3, "[s/rad], shape (3,)")
      .vector("gamma4", &FParams::gamma4, "Coulomb amplitude [N m], shape (3,)")
      .vector("gamma5", &FParams::gamma5, "[s/rad], shape (3,)")
      .vector("gamma6", &FParams::gamma6, "viscous coefficient [N m s/rad], shape (3,)")
      .finish();

  py::class_<Friction<double>> friction(m, "Friction", "Joint friction torque of eq. (36).");
  def_copy_and_pickle(
      friction, [](const Friction<double>& f) { return py::make_tuple(f.params()); },
      [](const py::tuple& t) { return Friction<double>(t[0].cast<FParams>()); });
  friction.def(py::init<const FParams&>(), py::arg("params") = FParams());
  def_init_diagnosis(friction, "Friction",
                     {Param("params", Param::kPositional, instance_of<FParams>("params"),
                            py::type::of<FParams>())});
  friction.def_property_readonly(
          "params", [](const Friction<double>& f) { return f.params(); },
          "A copy of the coefficients: changing it does not change this model.")
      .def("__repr__", [](const Friction<double>& f) {
        return "Friction(" + repr_of(py::cast(f.params())) + ")";
      })
      .def(
          "torque",
          [](const Friction<double>& f, py::object dtheta) {
            return to_numpy(f.torque(to_vec3(dtheta, "dtheta")));
          },
          py::arg("dtheta"), "Friction torque [N m] at joint velocity dtheta [rad/s].");

  py::class_<Robot> robot(m, "DeltaRobot",
                          "The 3-DoF Delta robot model: closed-form kinematics and the dynamics "
                          "of eq. (1). Conventions: docs/conventions.md.");
  def_copy_and_pickle(
      robot, [](const Robot& r) { return py::make_tuple(r.params()); },
      [](const py::tuple& t) { return Robot(t[0].cast<Params>()); });
  robot.def(py::init<const Params&>(), py::arg("params") = Params());
  def_init_diagnosis(robot, "DeltaRobot",
                     {Param("params", Param::kPositional, instance_of<Params>("params"),
                            py::type::of<Params>())});
  robot.def_property_readonly(
          "params", [](const Robot& r) { return r.params(); },
          "A copy of the parameters: changing it does not change this robot.")
      .def_property_readonly("nominal_inertia", &Robot::nominal_inertia,
                             "Constant nominal arm inertia I of eq. (2) [kg m^2].")
      .def(
          "ik",
          [](const Robot& r, py::object p) {
            const Vec3<double> pv = to_vec3(p, "p");
            Vec3<double> theta;
            check(r.ik(pv, theta), "ik at p = " + repr_of(to_numpy(pv)), "p");
            return to_numpy(theta);
          },
          py::arg("p"), "Inverse kinematics: platform position p [m] -> joint angles [rad].")
      .def(
          "fk",
          [](const Robot& r, py::object theta) {
            const Vec3<double> t = to_vec3(theta, "theta");
            Vec3<double> p;
            check(r.fk(t, p), "fk at theta = " + repr_of(to_numpy(t)), "theta");
            return to_numpy(p);
          },
          py::arg("theta"), "Forward kinematics: joint angles [rad] -> platform position [m].")
      .def(
          "jacobian",
          [](const Robot& r, py::object theta) {
            Mat3<double> J;
            check(r.jacobian(to_vec3(theta, "theta"), J), "jacobian", "theta");
            return to_numpy(J);
          },
          py::arg("theta"), "Jacobian J with p_dot = J theta_dot [m/rad].")
      .def(
          "jacobian_dot",
          [](const Robot& r, py::object theta, py::object dtheta) {
            Mat3<double> Jd;
            check(r.jacobian_dot(to_vec3(theta, "theta"), to_vec3(dtheta, "dtheta"), Jd),
                  "jacobian_dot", "theta");
            return to_numpy(Jd);
          },
          py::arg("theta"), py::arg("dtheta"), "Closed-form time derivative of the Jacobian.")
      .def(
          "mass_matrix",
          [](const Robot& r, py::object theta) {
            Mat3<double> M;
            check(r.mass_matrix(to_vec3(theta, "theta"), M), "mass_matrix", "theta");
            return to_numpy(M);
          },
          py::arg("theta"), "Inertia matrix M(theta) [kg m^2].")
      .def(
          "coriolis",
          [](const Robot& r, py::object theta, py::object dtheta) {
            Mat3<double> C;
            check(r.coriolis(to_vec3(theta, "theta"), to_vec3(dtheta, "dtheta"), C), "coriolis", "theta");
            return to_numpy(C);
          },
          py::arg("theta"), py::arg("dtheta"),
          "Coriolis/centrifugal matrix C(theta, dtheta); the torque is C @ dtheta.")
      .def(
          "gravity",
          [](const Robot& r, py::object theta) {
            Vec3<double> G;
            check(r.gravity(to_vec3(theta, "theta"), G), "gravity", "theta");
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
            check(r.forward_dynamics(t, dt, u, friction, dd, kin), "forward_dynamics", "theta");
            return to_numpy(dd);
          },
          py::arg("theta"), py::arg("dtheta"), py::arg("tau"), py::arg("friction") = nullptr,
          "Joint accelerations [rad/s^2] under torque tau; friction-free unless a Friction "
          "is given.")
      .def("__repr__", [](const Robot& r) {
        return "DeltaRobot(" + repr_of(py::cast(r.params())) + ")";
      });
}

}  // namespace deltaest::python
