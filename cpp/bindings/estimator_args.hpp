// estimator_args.hpp — what the estimator bindings share: the plant facts from robot= or
// inertia=, and fixed-size state from the NumPy arrays of a pickle.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "config_class.hpp"
#include "convert.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "errors.hpp"

namespace deltaest::python {

/// `robot` as a DeltaRobot (the Table 2 robot for None), or deltaest.Error naming "robot".
inline DeltaRobot<double> robot_of(const py::object& robot) {
  if (robot.is_none()) return DeltaRobot<double>();
  if (!py::isinstance<DeltaRobot<double>>(robot)) {
    raise_error("robot must be a DeltaRobot, got " + repr_of(robot), "robot");
  }
  return robot.cast<DeltaRobot<double>>();
}

/// Ī from `robot` (a DeltaRobot), else from `inertia` (a number, for a robot that is not a
/// Delta), else the Table 2 robot's; giving both is an error.
inline double inertia_of(const py::object& robot, const py::object& inertia) {
  if (!robot.is_none() && !inertia.is_none()) {
    raise_error("give robot= or inertia=, not both (robot= takes its nominal inertia)", "inertia");
  }
  if (!inertia.is_none()) return to_number(inertia, "inertia");
  return robot_of(robot).nominal_inertia();
}

/// A fixed-size vector or matrix from a NumPy array of exactly its shape (pickled state).
template <typename M>
M from_numpy(const py::handle& obj, const char* name) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a || a.size() != M::SizeAtCompileTime) raise_error(std::string(name) + ": bad shape", name);
  M m;
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) m(i, j) = a.data()[i * m.cols() + j];
  return m;
}

/// The running state of an AKF as the tuple of its pickle: (x, P, Q, R, e_bar, omega_bar).
inline py::tuple akf_state_tuple(const AkfState<double>& s) {
  return py::make_tuple(to_numpy(s.x), to_numpy(s.P), to_numpy(s.q), to_numpy(s.r),
                        to_numpy(s.e_bar), to_numpy(s.omega_bar));
}

/// The inverse of akf_state_tuple.
inline AkfState<double> akf_state_from(const py::tuple& t) {
  AkfState<double> s;
  s.x = from_numpy<StateVec<double>>(t[0], "x");
  s.P = from_numpy<StateMat<double>>(t[1], "P");
  s.q = from_numpy<StateVec<double>>(t[2], "Q");
  s.r = from_numpy<MeasVec<double>>(t[3], "R");
  s.e_bar = from_numpy<MeasVec<double>>(t[4], "e_bar");
  s.omega_bar = from_numpy<StateVec<double>>(t[5], "omega_bar");
  return s;
}

}  // namespace deltaest::python
