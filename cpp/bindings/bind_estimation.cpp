// bind_estimation.cpp — Python bindings (double) of the disturbance estimators: AkfConfig,
// LfdmConfig, Akf, AkfDecoupled, Lfdm and Amb. Inputs pass through convert.hpp, so a wrong shape
// or a non-finite value raises deltaest.Error naming the argument; a step whose status is not kOk
// raises deltaest.Error with the reason and the status. Either way the estimator's state is left
// as it was. Each estimator pickles and copies with its whole state (state()/restore()).
#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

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
using Robot = DeltaRobot<double>;

template <typename Filter>
py::tuple akf_state(const Filter& f) {
  return akf_state_tuple(f.state());
}

template <typename Filter>
void akf_restore(Filter& f, const py::tuple& t) {
  check(f.restore(akf_state_from<Filter::kJointCount>(t)), "restoring the filter state");
}

/// `config` as the AkfConfig of `Filter`'s joint count (None: the defaults), or deltaest.Error
/// naming "config" (require_akf_config; `cls` is the Python class that dispatches on joints).
template <typename Filter>
typename Filter::Config akf_config_of(const py::object& config, const std::string& cls) {
  using Cfg = typename Filter::Config;
  if (config.is_none()) return Cfg();
  require_akf_config<Filter::kJointCount>(config, cls);
  return config.cast<Cfg>();
}

/// "inertia=0.004" when every joint has the same Ī, else "inertia=[...]".
template <typename Filter>
std::string inertia_repr(const Filter& f) {
  return "inertia=" + vector_repr(f.inertias());
}

template <typename Filter>
void bind_akf_like(py::module_& m, const char* name, const char* doc) {
  constexpr int n = Filter::kJointCount, ns = Filter::kStateCount,
                nm = Filter::kMeasurementCount;
  constexpr bool delta = n == kJoints;
  const std::string py_name = class_name(name, n);
  const std::string step_what = py_name + ".step";
  const std::string predict_what = py_name + ".predict";
  const std::string N = std::to_string(n), S = std::to_string(ns), M = std::to_string(nm);
  const std::string d = delta ? std::string(doc)
                              : std::string(doc) + " This class is for " + N +
                                    " joints: deltaest." + name + "(joints=" + N + ", ...) builds it.";
  py::class_<Filter> cls(m, keep(py_name), keep(d));
  const char* init_doc =
      delta ? "Builds the filter at the configuration's initial values. The nominal inertia I comes "
              "from robot= (a DeltaRobot), or inertia= for a robot that is not a Delta, else "
              "from the Table 2 robot; dt is the sample time T "
              "[s]; joints= (3 here; 1 or 6 give the filter of that many joints). Raises "
              "deltaest.Error naming a bad field."
            : keep("Builds the filter of " + N + " joints at the configuration's initial values "
                   "(config: an AkfConfig(joints=" + N + "), Table 4 by default). inertia= is the "
                   "nominal inertia I_j [kg m^2], one number for every joint or " + N + " numbers "
                   "(default: the Table 2 robot's on every joint); dt is the sample time T [s]. "
                   "Raises deltaest.Error naming a bad field.");
  if constexpr (delta) {
    cls.def(py::init([py_name](const AkfCfg& config, const py::object& robot,
                               const py::object& inertia, const py::object& dt,
                               const py::object& joints) {
              check_joints(joints, n, py_name);
              return build_estimator<Filter>(config, robot, inertia, to_number(dt, "dt"));
            }),
            py::arg("config") = AkfCfg(), py::kw_only(), py::arg("robot") = py::none(),
            py::arg("inertia") = py::none(), py::arg("dt") = kPaperSampleTime,
            py::arg("joints") = py::none(), init_doc);
  } else {
    cls.def(py::init([py_name, name](const py::object& config, const py::object& robot,
                                     const py::object& inertia, const py::object& dt,
                                     const py::object& joints) {
              check_joints(joints, n, py_name);
              return build_estimator<Filter>(akf_config_of<Filter>(config, name), robot,
                                             inertia, to_number(dt, "dt"));
            }),
            py::arg("config") = py::none(), py::kw_only(), py::arg("robot") = py::none(),
            py::arg("inertia") = py::none(), py::arg("dt") = kPaperSampleTime,
            py::arg("joints") = n, init_doc);
  }
  // The config of the Delta's filter is typed (pybind11 refuses another before the lambda).
  def_init_diagnosis(
      cls, py_name,
      estimator_params(Param(
          "config", Param::kPositional,
          [name](const py::handle& v) { require_akf_config<n>(v, name); },
          py::type::of<typename Filter::Config>())));
  cls.def(
         "step",
         [step_what](Filter& f, const py::object& z, const py::object& u) {
           const typename Filter::MVec zv = to_vector<nm>(z, "z");
           const typename Filter::JVec uv = to_vector<n>(u, "u");
           check(f.step(zv, uv), step_what);
           return to_numpy(f.estimate());
         },
         py::arg("z"), py::arg("u"),
         keep("One sample, eqs. (9)-(23), (23R). z = [theta, dtheta] measured at t_k, shape (" + M +
              ",) [rad, rad/s]; u = the torque held over [t_(k-1), t_k], shape (" + N +
              ",) [N m]. Returns the disturbance estimate zeta_hat, shape (" + N +
              ",) [N m]. Raises deltaest.Error (state unchanged) for a wrong shape, a "
              "non-finite input, or a failed factorisation of S."))
      .def(
          "predict",
          [predict_what](Filter& f, const py::object& u) {
            check(f.predict(to_vector<n>(u, "u")), predict_what, "u");
            return to_numpy(f.estimate());
          },
          py::arg("u"),
          keep("A dropped sample: prediction only, eqs. (9)-(10); Q, R and the running means are "
               "unchanged. u = the torque held over the last interval, shape (" + N +
               ",) [N m]. Returns zeta_hat, shape (" + N + ",) [N m]."))
      .def("reset", &Filter::reset, "Back to the configuration's initial values.")
      .def_property_readonly(
          "x", [](const Filter& f) { return to_numpy(f.x()); },
          keep("State estimate [theta (rad), dtheta (rad/s), zeta (N m)], shape (" + S + ",)."))
      .def_property_readonly(
          "P", [](const Filter& f) { return to_numpy(f.P()); },
          keep("Estimation error covariance, shape (" + S + ", " + S + "), symmetric."))
      .def_property_readonly(
          "Q",
          [](const Filter& f) { return to_numpy(typename Filter::SMat(f.q_diag().asDiagonal())); },
          keep("Process noise covariance carried to the next sample, |diag Q(k)| of eq. (23), as "
               "a diagonal matrix, shape (" + S + ", " + S + ")."))
      .def_property_readonly(
          "R",
          [](const Filter& f) {
            return to_numpy(Eigen::Matrix<double, nm, nm>(f.r_diag().asDiagonal()));
          },
          keep("Measurement noise covariance carried to the next sample, |diag R(k)| of eq. "
               "(23R), as a diagonal matrix, shape (" + M + ", " + M + ")."))
      .def_property_readonly(
          "e_bar", [](const Filter& f) { return to_numpy(f.e_bar()); },
          keep("Running mean innovation e_bar(k) of eq. (13), shape (" + M + ",)."))
      .def_property_readonly(
          "omega_bar", [](const Filter& f) { return to_numpy(f.omega_bar()); },
          keep("Running mean state error omega_bar(k) of eq. (20), shape (" + S + ",)."))
      .def_property_readonly(
          "estimate", [](const Filter& f) { return to_numpy(f.estimate()); },
          keep("Current disturbance estimate zeta_hat = x[" + std::to_string(2 * n) + ":" + S +
               "], shape (" + N + ",) [N m]."))
      .def_property_readonly(
          "config", [](const Filter& f) { return f.config(); },
          "A copy of the configuration the filter was built with.")
      .def_property_readonly("dt", &Filter::dt, "Sample time T [s].")
      .def_property_readonly(
          "guarded_samples", &Filter::guarded_samples,
          "Number of accepted steps since construction or reset() in which eq. (14)'s R(k) was "
          "not positive definite, so that the step used the safeguard's biased estimate "
          "alpha1 R(k-1) + (e - e_bar)(e - e_bar)^T/(N_R - 1) instead (docs/estimators.md, "
          "Numerics). A diagnostic, not part of the state: a copy or an unpickled filter "
          "counts from 0.")
      .def("__repr__", [name](const Filter& f) {
        const std::string joints = delta ? "" : "joints=" + std::to_string(n) + ", ";
        return std::string(name) + "(" + repr_of(py::cast(f.config())) + ", " + joints +
               inertia_repr(f) + ", dt=" + float_repr(f.dt()) + ")";
      });
  def_joint_properties(cls);
  def_copy_and_pickle(
      cls,
      [](const Filter& f) {
        return py::make_tuple(f.config(), to_numpy(f.inertias()), f.dt(), akf_state(f));
      },
      [](const py::tuple& t) {
        // The inertia: one number in the pickles of earlier versions, one per joint now.
        Filter f(t[0].cast<typename Filter::Config>(), per_entry<n>(t[1], "inertia"),
                 t[2].cast<double>());
        akf_restore(f, t[3].cast<py::tuple>());
        return f;
      });
}

/// AkfConfig for `n` joints: the class "AkfConfig" for three, "AkfConfig<n>" otherwise.
template <int n>
void bind_akf_config(py::module_& m) {
  using Cfg = AkfConfig<double, n>;
  const std::string N = std::to_string(n), S = std::to_string(3 * n), M = std::to_string(2 * n);
  const std::string doc =
      "Tuning and initial values of the AKF (defaults: paper Table 4, in every entry). r0, q0, "
      "p0 are the diagonals of R(0), Q(0), P(0); every vector may be given as one number, used "
      "for all its entries. The nominal inertia and the sample time are the filter's, not the "
      "tuning's. joints= gives the sizes for that many joints (" +
      std::string(kCompiledJoints) + "; 3 by default, the Delta's)" +
      (n == kJoints ? std::string(".") : "; this class is for " + N + ".");
  ConfigClass<Cfg>(m, keep(class_name("AkfConfig", n)), keep(doc))
      .template vector<2 * n>("r0", &Cfg::r0,
                              keep("diag R(0), shape (" + M + ",) [rad^2 x" + N +
                                   ", (rad/s)^2 x" + N + "]; > 0."))
      .template vector<3 * n>("q0", &Cfg::q0,
                              keep("diag Q(0), shape (" + S + ",) [rad^2, (rad/s)^2, (N m)^2, " +
                                   N + " each]; > 0."))
      .template vector<3 * n>("p0", &Cfg::p0,
                              keep("diag P(0), shape (" + S + ",), units as q0; > 0."))
      .template vector<3 * n>("x0", &Cfg::x0,
                              keep("Initial state [theta, dtheta, zeta], shape (" + S + ",)."))
      .template vector<2 * n>("e_bar0", &Cfg::e_bar0,
                              keep("Initial mean innovation e_bar(0) of eq. (13), shape (" + M +
                                   ",)."))
      .template vector<3 * n>("omega_bar0", &Cfg::omega_bar0,
                              keep("Initial mean state error omega_bar(0) of eq. (20), shape (" +
                                   S + ",)."))
      .number("n_r", &Cfg::n_r, "N_R, memory of the R update, eqs. (12)-(15); > 1.")
      .number("n_q", &Cfg::n_q, "N_Q, memory of the Q update, eqs. (12), (20)-(22); > 1.")
      .flag("adaptive", &Cfg::adaptive,
            "Adapt Q and R (eqs. 12-25); False gives a plain Kalman filter.")
      .joints(n, "AkfConfig")
      .finish();
}

void bind_configs(py::module_& m) {
  bind_akf_config<1>(m);
  bind_akf_config<kJoints>(m);
  bind_akf_config<6>(m);
  dispatch_on_joints(m.attr("AkfConfig"), joint_classes(m, "AkfConfig"));
}

/// The LFDM of `n` joints as the class "Lfdm" (three) or "Lfdm<n>", and its configuration.
template <int n>
void bind_lfdm(py::module_& m) {
  using Cfg = LfdmConfig<double, n>;
  using LfdmD = Lfdm<double, n>;
  using JVec = typename LfdmD::JVec;
  constexpr bool delta = n == kJoints;
  const std::string N = std::to_string(n), py_name = class_name("Lfdm", n);
  ConfigClass<Cfg>(m, keep(class_name("LfdmConfig", n)),
                   keep("Tuning of the LFDM (default: section 6.1). joints= gives the size for "
                        "that many joints (" + std::string(kCompiledJoints) +
                        "; 3 by default, the Delta's)."))
      .template vector<n>("sigma", &Cfg::sigma,
                          keep("Filter constants sigma of eq. (25) [1/s], one number or shape (" +
                               N + ",)."))
      .joints(n, "LfdmConfig")
      .finish();
  py::class_<LfdmD> lfdm(
      m, keep(py_name),
      keep("Low-pass filtered dynamic model, eqs. (24)-(31): the filtered disturbance zeta_f = "
           "Z[tau] - sigma I dtheta + sigma I Z[dtheta], Z(s) = sigma/(s + sigma), discretised "
           "exactly (zero-order hold for tau, first-order hold for dtheta). Needs no "
           "acceleration." +
           (delta ? std::string()
                  : " This class is for " + N + " joints: deltaest.Lfdm(joints=" + N +
                        ", ...) builds it.")));
  lfdm.def(py::init([py_name](const py::object& sigma, const py::object& robot,
                              const py::object& inertia, const py::object& dt,
                              const py::object& joints) {
             check_joints(joints, n, py_name);
             Cfg c;
             c.sigma = per_entry<n>(sigma, "sigma");
             return build_estimator<LfdmD>(c, robot, inertia, to_number(dt, "dt"));
           }),
           py::arg("sigma") = Cfg().sigma(0), py::kw_only(), py::arg("robot") = py::none(),
           py::arg("inertia") = py::none(), py::arg("dt") = kPaperSampleTime,
           py::arg("joints") = py::none(),
           keep("sigma: filter constant(s) [1/s], one number or shape (" + N + ",); the nominal "
                "inertia I from robot= (a DeltaRobot, three joints only), or inertia= (one "
                "number; for joints != 3 also one per joint) for a robot that is not a Delta, "
                "else from the Table 2 robot; dt: sample time T [s]; joints: the number of "
                "joints (" +
                std::string(kCompiledJoints) + "). Raises deltaest.Error naming a bad value."));
  def_init_diagnosis(lfdm, py_name, estimator_params(Param("sigma")));
  lfdm.def(
          "step",
          [py_name](LfdmD& f, const py::object& dtheta, const py::object& tau) {
            const JVec v = to_vector<n>(dtheta, "dtheta");
            const JVec t = to_vector<n>(tau, "tau");
            check(f.step(v, t), py_name + ".step");
            return to_numpy(f.estimate());
          },
          py::arg("dtheta"), py::arg("tau"),
          keep("One sample: dtheta = joint velocity at t_k, shape (" + N + ",) [rad/s]; tau = "
               "the torque held over [t_(k-1), t_k], shape (" + N + ",) [N m]. Returns zeta_f "
               "= Z[zeta], shape (" + N + ",) [N m]."))
      .def("reset", &LfdmD::reset, "Back to rest: filter states and previous velocity zero.")
      .def_property_readonly(
          "estimate", [](const LfdmD& f) { return to_numpy(f.estimate()); },
          keep("Filtered disturbance after the last step, shape (" + N + ",) [N m]."))
      .def_property_readonly(
          "sigma", [](const LfdmD& f) { return to_numpy(f.config().sigma); },
          keep("Filter constants sigma, shape (" + N + ",) [1/s]."))
      .def_property_readonly(
          "config", [](const LfdmD& f) { return f.config(); }, "A copy of the configuration.")
      .def_property_readonly("dt", &LfdmD::dt, "Sample time T [s].")
      .def("__repr__", [](const LfdmD& f) {
        return "Lfdm(sigma=" + vector_repr(f.config().sigma) +
               (delta ? std::string() : ", joints=" + std::to_string(n)) +
               ", inertia=" + vector_repr(f.inertias()) + ", dt=" + float_repr(f.dt()) + ")";
      });
  def_joint_properties(lfdm);
  def_copy_and_pickle(
      lfdm,
      [](const LfdmD& f) {
        const auto s = f.state();
        return py::make_tuple(f.config(), to_numpy(f.inertias()), f.dt(), to_numpy(s.y_tau),
                              to_numpy(s.y_v), to_numpy(s.v_prev), to_numpy(s.estimate));
      },
      [](const py::tuple& t) {
        // The inertia: one number in the pickles of earlier versions, one per joint now.
        LfdmD f(t[0].cast<Cfg>(), JVec(per_entry<n>(t[1], "inertia")), t[2].cast<double>());
        typename LfdmD::State s;
        s.y_tau = from_numpy<JVec>(t[3], "y_tau");
        s.y_v = from_numpy<JVec>(t[4], "y_v");
        s.v_prev = from_numpy<JVec>(t[5], "v_prev");
        s.estimate = from_numpy<JVec>(t[6], "estimate");
        check(f.restore(s), "restoring the LFDM state");
        return f;
      });
}

}  // namespace

void bind_estimation(py::module_& m) {
  bind_configs(m);

  const char* akf_doc =
      "Adaptive Kalman filter of eqs. (6)-(23), (23R) on the extended state [theta, dtheta, zeta]; "
      "measurements z = [theta, dtheta], input u = tau.";
  bind_akf_like<AkfN<double, 1>>(m, "Akf", akf_doc);
  bind_akf_like<Akf<double>>(m, "Akf", akf_doc);
  bind_akf_like<AkfN<double, 6>>(m, "Akf", akf_doc);
  dispatch_on_joints(m.attr("Akf"), joint_classes(m, "Akf"));
  const char* decoupled_doc =
      "Per-joint AKF: independent 3-state filters, one per joint, with the same configuration, "
      "interface and state layout as Akf. An approximation: it drops the cross-joint entries of "
      "the innovation outer product of eq. (14), the only terms that couple the joints in Akf; "
      "with adaptive=False the two filters agree to rounding.";
  bind_akf_like<AkfDecoupledN<double, 1>>(m, "AkfDecoupled", decoupled_doc);
  bind_akf_like<AkfDecoupled<double>>(m, "AkfDecoupled", decoupled_doc);
  bind_akf_like<AkfDecoupledN<double, 6>>(m, "AkfDecoupled", decoupled_doc);
  dispatch_on_joints(m.attr("AkfDecoupled"), joint_classes(m, "AkfDecoupled"));

  bind_lfdm<1>(m);
  bind_lfdm<kJoints>(m);
  bind_lfdm<6>(m);
  dispatch_on_joints(m.attr("LfdmConfig"), joint_classes(m, "LfdmConfig"));
  dispatch_on_joints(m.attr("Lfdm"), joint_classes(m, "Lfdm"));

  // ---- Amb ----------------------------------------------------------------------------------
  using AmbD = Amb<double>;
  py::class_<AmbD> amb(m, "Amb",
                       "Acceleration-measurement-based estimate, eq. (33): zeta_hat = tau - I "
                       "J^-1 (a - Jdot dtheta), with a the measured platform acceleration and J, "
                       "Jdot from the robot model.");
  amb.def(py::init<const Robot&>(), py::arg("robot"),
          "Keeps a copy of robot; I is robot.nominal_inertia.");
  def_init_diagnosis(amb, "Amb", {Param("robot", Param::kRequired, &require_robot)},
                     {{"robot", "a DeltaRobot; DeltaRobot() is the Table 2 robot"},
                      {"joints", "the AMB uses the Delta's kinematics: three joints only"}});
  amb.def(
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
