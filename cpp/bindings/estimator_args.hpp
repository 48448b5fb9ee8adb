// estimator_args.hpp — what the estimator bindings share: the plant facts from robot= or
// inertia=, and fixed-size state from the NumPy arrays of a pickle.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "config_class.hpp"
#include "convert.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "errors.hpp"
#include "signature.hpp"

namespace deltaest::python {

/// deltaest.Error naming "robot" unless `robot` is a DeltaRobot (for DeltaParams, the message
/// says how to build the robot of them).
inline void require_robot(const py::handle& robot) {
  if (py::isinstance<DeltaRobot<double>>(robot)) return;
  const std::string hint = py::isinstance<DeltaParams<double>>(robot)
                               ? "; DeltaRobot(params) builds one from DeltaParams"
                               : "";
  raise_error("robot must be a DeltaRobot, got " + repr_of(robot) + hint, "robot");
}

/// `robot` as a DeltaRobot (the Table 2 robot for None), or deltaest.Error naming "robot".
inline DeltaRobot<double> robot_of(const py::object& robot) {
  if (robot.is_none()) return DeltaRobot<double>();
  require_robot(robot);
  return robot.cast<DeltaRobot<double>>();
}

/// deltaest.Error naming "config" unless `config` is the AkfConfig of `n` joints; for the
/// AkfConfig of another joint count the message says how `cls` ("Akf", "AkfDecoupled"; empty:
/// a filter of three joints only) builds the filter of that count.
template <int n>
void require_akf_config(const py::handle& config, const std::string& cls) {
  if (py::isinstance<AkfConfig<double, n>>(config)) return;
  std::string hint;
  const std::string type = py::str(py::type::of(config).attr("__name__"));
  if (type.rfind("AkfConfig", 0) == 0 && py::hasattr(config, "joints")) {
    const std::string joints = py::str(config.attr("joints"));
    hint = cls.empty() ? "; this filter is for the Delta's three joints"
                       : "; " + cls + "(config, joints=" + joints + ") builds the filter of " +
                             joints + " joints";
  }
  raise_error("config must be an AkfConfig(joints=" + std::to_string(n) + "), got " +
                  repr_of(config) + hint,
              "config");
}

/// The parameters `first`, then the keyword-only robot, inertia, dt and joints of an estimator
/// that build_estimator() builds (for the diagnosis of signature.hpp).
inline std::vector<Param> estimator_params(Param first) {
  return {std::move(first), Param("robot", Param::kKeyword), Param("inertia", Param::kKeyword),
          Param("dt", Param::kKeyword), Param("joints", Param::kKeyword)};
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
template <int N>
py::tuple akf_state_tuple(const AkfState<double, N>& s) {
  return py::make_tuple(to_numpy(s.x), to_numpy(s.P), to_numpy(s.q), to_numpy(s.r),
                        to_numpy(s.e_bar), to_numpy(s.omega_bar));
}

/// The inverse of akf_state_tuple.
template <int N = kJoints>
AkfState<double, N> akf_state_from(const py::tuple& t) {
  using State = AkfState<double, N>;
  State s;
  s.x = from_numpy<typename State::SVec>(t[0], "x");
  s.P = from_numpy<decltype(s.P)>(t[1], "P");
  s.q = from_numpy<typename State::SVec>(t[2], "Q");
  s.r = from_numpy<typename State::MVec>(t[3], "R");
  s.e_bar = from_numpy<typename State::MVec>(t[4], "e_bar");
  s.omega_bar = from_numpy<typename State::SVec>(t[5], "omega_bar");
  return s;
}

/// A docstring built at run time, kept alive for the module's lifetime.
inline const char* keep(std::string s) {
  static std::vector<std::unique_ptr<std::string>> kept;
  kept.push_back(std::make_unique<std::string>(std::move(s)));
  return kept.back()->c_str();
}

/// `name` for the Delta's three joints, `name` + N otherwise ("Akf6"): the Python class.
inline std::string class_name(const char* name, int n) {
  return n == kJoints ? std::string(name) : std::string(name) + std::to_string(n);
}

/// {1: m.<name>1, 6: m.<name>6}: the classes of the other compiled joint counts; with
/// `three`, 3: m.<name>3 as well (a three-joint class that is not the Delta's).
inline py::dict joint_classes(const py::module_& m, const char* name, bool three = false) {
  py::dict d;
  for (const int n : {1, 3, 6}) {
    if (n != kJoints || three) d[py::int_(n)] = m.attr((name + std::to_string(n)).c_str());
  }
  return d;
}

/// The joint counts N for which the library compiles the estimators that need no Delta
/// kinematics (src/estimation.cpp), as the bindings' messages name them.
inline constexpr const char* kCompiledJoints = "1, 3, 6";

/// Makes `cls`, the class for the Delta's three joints, dispatch on the keyword `joints`:
/// `cls(..., joints=n)` for an n of `others` returns `others[n](..., joints=n)`, an object of
/// that joint count's class; without `joints`, or with joints=3 when `others` has no 3, it builds
/// `cls` itself (whose constructor then accepts joints=3). Any other n raises deltaest.Error
/// naming "joints".
inline void dispatch_on_joints(const py::object& cls, const py::dict& others) {
  const py::object base_new = cls.attr("__new__");
  const std::string name = py::str(cls.attr("__name__"));
  cls.attr("__new__") = py::staticmethod(py::cpp_function(
      [base_new, others, name](const py::object& type, const py::args& args,
                               const py::kwargs& kw) -> py::object {
        if (kw.contains("joints")) {
          const py::object v = kw["joints"];
          const bool integer = !is_boolean(v) && PyIndex_Check(v.ptr());
          const py::object n = integer ? py::object(py::int_(v)) : py::object(py::none());
          if (!integer || (!others.contains(n) && !n.equal(py::int_(kJoints)))) {
            raise_error(name + ": joints must be one of " + kCompiledJoints +
                            " (the joint counts the library compiles), got " + repr_of(v),
                        "joints");
          }
          if (others.contains(n)) return others[n](*args, **kw);
        }
        return base_new(type);
      }));
}

/// The joint count of the keyword argument `joints` of a class for `n` joints: deltaest.Error
/// unless it is `n` (a class built directly rather than through dispatch_on_joints).
inline void check_joints(const py::object& joints, int n, const std::string& what) {
  if (joints.is_none()) return;
  if (is_boolean(joints) || !PyIndex_Check(joints.ptr()) ||
      !py::int_(joints).equal(py::int_(n))) {
    raise_error(what + " is for joints=" + std::to_string(n) + ", got joints=" + repr_of(joints),
                "joints");
  }
}

/// Per-joint Ī [kg m²] of an estimator of `N` != 3 joints: `inertia` as one number (every
/// joint) or `N` numbers; None gives the Table 2 robot's Ī on every joint. A `robot` (a Delta,
/// three joints) is an error.
template <int N>
Eigen::Matrix<double, N, 1> joint_inertias(const py::object& robot, const py::object& inertia) {
  if (!robot.is_none()) {
    raise_error("robot= is a Delta robot of 3 joints; for joints=" + std::to_string(N) +
                    " give inertia= (one number or " + std::to_string(N) + ")",
                "robot");
  }
  if (inertia.is_none()) {
    return Eigen::Matrix<double, N, 1>::Constant(DeltaRobot<double>().nominal_inertia());
  }
  return per_entry<N>(inertia, "inertia");
}

/// The properties `inertias` (Ī_j of every joint), `joints` and `inertia` of an estimator of
/// any joint count: `inertia` is the number it always was for the Delta's three joints (the
/// first joint's Ī) and the array of N for the others.
template <typename F>
void def_joint_properties(py::class_<F>& cls) {
  constexpr int n = F::kJointCount;
  const std::string shape = "shape (" + std::to_string(n) + ",) [kg m^2].";
  cls.def_property_readonly(
      "inertias", [](const F& f) { return to_numpy(f.inertias()); },
      keep("Nominal inertia I_j of every joint, " + shape));
  cls.def_property_readonly("joints", [](const F&) { return n; }, "Number of joints N.");
  if constexpr (n == kJoints) {
    cls.def_property_readonly("inertia", &F::inertia,
                              "Nominal inertia I [kg m^2] (of the first joint, where inertia= "
                              "gave one per joint: see inertias).");
  } else {
    cls.def_property_readonly(
        "inertia", [](const F& f) { return to_numpy(f.inertias()); },
        keep("Nominal inertia I_j of every joint, " + shape));
  }
}

/// An estimator `F` (Akf, AkfDecoupled, Lfdm, Eso of any joint count) built from `config`, the
/// plant facts robot= / inertia= and `dt`, after validation (deltaest.Error naming the bad
/// field). For the Delta's three joints exactly as always (inertia_of: robot= or one number);
/// for N != 3 one number or N (joint_inertias), a bad entry reported as "inertia[j]".
template <typename F>
F build_estimator(const typename F::Config& config, const py::object& robot,
                  const py::object& inertia, double dt) {
  constexpr int n = F::kJointCount;
  const bool one = PyFloat_Check(inertia.ptr()) || PyLong_Check(inertia.ptr());
  if (n == kJoints || (robot.is_none() && (inertia.is_none() || one))) {
    const double i = inertia_of(robot, inertia);
    raise_if_invalid(F::validate(config, i, dt));
    return F(config, i, dt);
  }
  const Eigen::Matrix<double, n, 1> i = joint_inertias<n>(robot, inertia);
  raise_if_invalid(F::validate(config, i, dt));
  return F(config, i, dt);
}

}  // namespace deltaest::python
