// bind_observers.cpp — Python bindings (double) of the observers deltaest compares the paper's
// estimators with: MomentumObserverConfig, EsoConfig, MomentumObserver (the Delta's model, and
// MomentumObserver1/3/6 on the caller's), Eso and ModelAidedAkf.
// As in bind_estimation.cpp: inputs pass through convert.hpp, so a wrong shape or a non-finite
// value raises deltaest.Error naming the argument; a step whose status is not kOk raises
// deltaest.Error with the reason and the status; either way the state is left as it was. Each
// observer pickles and copies with its whole state (state()/restore()). run() is bind_batch.cpp's.
#include <pybind11/pybind11.h>

#include <Eigen/Cholesky>

#include <string>

#include "config_class.hpp"
#include "convert.hpp"
#include "estimator_args.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"

namespace deltaest::python {

namespace {

using Robot = DeltaRobot<double>;
using MoCfg = MomentumObserverConfig<double>;
using Mo = MomentumObserver<double>;
using Maa = ModelAidedAkf<double>;

/// `friction` as a Friction model, or None; deltaest.Error naming "friction" otherwise.
const Friction<double>* friction_of(const py::object& friction) {
  if (friction.is_none()) return nullptr;
  if (!py::isinstance<Friction<double>>(friction)) {
    raise_error("friction must be a Friction or None, got " + repr_of(friction), "friction");
  }
  return &friction.cast<const Friction<double>&>();
}

void bind_momentum_observer(py::module_& m) {
  py::class_<Mo> cls(m, "MomentumObserver",
                     "Generalised momentum observer on the robot model M, C, G: its residual r "
                     "follows the unmodelled joint torque d through first-order lags of bandwidth "
                     "K_O, and zeta_hat = tau - I M^-1 (tau - C dtheta - G - r) is the paper's "
                     "zeta (docs/estimators.md, Momentum observer).");
  cls.def(py::init([](const py::object& robot, const py::object& gain, const py::object& dt) {
            MoCfg c;
            c.gain = per_entry<kJoints>(gain, "gain");
            const Robot r = robot_of(robot);
            const double t = to_number(dt, "dt");
            raise_if_invalid(Mo::validate(c, t));
            return Mo(c, r, t);
          }),
          py::arg("robot") = py::none(), py::kw_only(), py::arg("gain") = MoCfg().gain(0),
          py::arg("dt") = kPaperSampleTime,
          "robot: the model (a DeltaRobot; None for the Table 2 robot); gain: K_O [1/s], one "
          "number or shape (3,); dt: sample time T [s]. Raises deltaest.Error naming a bad value.");
  // joints= reaches the class of that joint count (dispatch_on_joints), never this constructor.
  def_init_diagnosis(cls, "MomentumObserver",
                     {Param("robot"), Param("gain", Param::kKeyword), Param("dt", Param::kKeyword),
                      Param("joints", Param::kKeyword)});
  cls.def(
          "step",
          [](Mo& o, const py::object& theta, const py::object& dtheta, const py::object& tau) {
            const Vec3<double> th = to_vec3(theta, "theta");
            const Vec3<double> w = to_vec3(dtheta, "dtheta");
            const Vec3<double> t = to_vec3(tau, "tau");
            check(o.step(th, w, t), "MomentumObserver.step", "theta");
            return to_numpy(o.estimate());
          },
          py::arg("theta"), py::arg("dtheta"), py::arg("tau"),
          "One sample: theta [rad] and dtheta [rad/s] measured at t_k, tau held over "
          "[t_(k-1), t_k] [N m], each shape (3,). Returns zeta_hat, shape (3,) [N m]. Raises "
          "deltaest.Error (state unchanged) for a wrong shape, a non-finite input, or a pose the "
          "model cannot evaluate.")
      .def("skip", &Mo::skip,
           "A sample without theta or dtheta: r and zeta_hat held; the next step records the "
           "momentum afresh.")
      .def("reset", &Mo::reset, "Back to rest: the next step starts the observer again.")
      .def_property_readonly(
          "estimate", [](const Mo& o) { return to_numpy(o.estimate()); },
          "zeta_hat after the last step, shape (3,) [N m].")
      .def_property_readonly(
          "residual", [](const Mo& o) { return to_numpy(o.residual()); },
          "The residual r, the estimate of the unmodelled joint torque d, shape (3,) [N m].")
      .def_property_readonly(
          "momentum", [](const Mo& o) { return to_numpy(o.momentum()); },
          "The generalised momentum p = M dtheta of the last step, shape (3,) [kg m^2/s].")
      .def_property_readonly(
          "poles", [](const Mo& o) { return to_numpy(o.poles()); },
          "The discrete poles exp(-K_O T) of the residual, shape (3,).")
      .def_property_readonly(
          "gain", [](const Mo& o) { return to_numpy(o.config().gain); }, "K_O, shape (3,) [1/s].")
      .def_property_readonly(
          "config", [](const Mo& o) { return o.config(); }, "A copy of the configuration.")
      .def_property_readonly(
          "robot", [](const Mo& o) { return o.robot(); }, "A copy of the robot model.")
      .def_property_readonly("inertia", &Mo::inertia, "Nominal inertia I of the robot [kg m^2].")
      .def_property_readonly("dt", &Mo::dt, "Sample time T [s].")
      .def("__repr__", [](const Mo& o) {
        return "MomentumObserver(" + repr_of(py::cast(o.robot())) +
               ", gain=" + vector_repr(o.config().gain) + ", dt=" + float_repr(o.dt()) + ")";
      });
  def_copy_and_pickle(
      cls,
      [](const Mo& o) {
        const auto s = o.state();
        return py::make_tuple(o.robot(), o.config(), o.dt(), to_numpy(s.residual),
                              to_numpy(s.momentum), to_numpy(s.beta), to_numpy(s.estimate),
                              s.started);
      },
      [](const py::tuple& t) {
        Mo o(t[1].cast<MoCfg>(), t[0].cast<Robot>(), t[2].cast<double>());
        typename Mo::State s;
        s.residual = from_numpy<Vec3<double>>(t[3], "residual");
        s.momentum = from_numpy<Vec3<double>>(t[4], "momentum");
        s.beta = from_numpy<Vec3<double>>(t[5], "beta");
        s.estimate = from_numpy<Vec3<double>>(t[6], "estimate");
        s.started = t[7].cast<bool>();
        check(o.restore(s), "restoring the momentum observer state");
        return o;
      });
}

/// deltaest.Error for a step of a momentum observer on the caller's model that failed, naming
/// the argument at fault: "M" for a matrix that is not symmetric or not positive definite.
template <typename F>
void check_model_step(Status status, const std::string& what, const typename F::JMat& M) {
  if (status == Status::kInvalidInput) {
    raise_error(what + ": M must be symmetric (a mass matrix with only one triangle filled in?), "
                       "max |M - M^T| = " + float_repr((M - M.transpose()).cwiseAbs().maxCoeff()) +
                    " for max |M| = " + float_repr(M.cwiseAbs().maxCoeff()),
                "M", status);
  }
  if (status == Status::kNumericalFailure &&
      Eigen::LLT<typename F::JMat>(M).info() != Eigen::Success) {
    raise_error(what + ": M must be positive definite (its Cholesky factorisation failed)", "M",
                status);
  }
  if (status == Status::kNumericalFailure) {
    raise_error(what + ": the model's terms or the estimate are not finite (an input too large "
                       "for double?): " + to_string(status),
                "", status);
  }
  check(status, what);
}

/// The momentum observer of `n` joints on the caller's model, as the class "MomentumObserver<n>"
/// (n = 3 too: the Delta's own model is "MomentumObserver"), and (n != 3) its configuration.
template <int n>
void bind_joint_momentum(py::module_& m) {
  using Cfg = MomentumObserverConfig<double, n>;
  using F = MomentumObserverN<double, n>;
  using JVec = typename F::JVec;
  using JMat = typename F::JMat;
  const std::string N = std::to_string(n), py_name = "MomentumObserver" + N;
  const std::string vec = "shape (" + N + ",)", mat = "shape (" + N + ", " + N + ")";
  if constexpr (n != kJoints) {
    ConfigClass<Cfg>(m, keep("MomentumObserverConfig" + N),
                     keep("Tuning of the momentum observer of " + N + " joints: "
                          "deltaest.MomentumObserverConfig(joints=" + N + ") builds it."))
        .template vector<n>("gain", &Cfg::gain,
                            keep("Observer gains K_O [1/s], one number or " + vec + "; > 0."))
        .joints(n, "MomentumObserverConfig")
        .finish();
  }
  py::class_<F> cls(
      m, keep(py_name),
      keep("Generalised momentum observer of a robot of " + N + " joints whose model M, C, G "
           "the caller evaluates at every sample (for example pinocchio's, for a serial arm): "
           "the residual r follows the unmodelled joint torque d through first-order lags of "
           "bandwidth K_O, and zeta_hat = tau - I M^-1 (tau - C dtheta - G - r) is the paper's "
           "zeta with one nominal inertia I_j per joint (docs/estimators.md, Momentum observer). "
           "deltaest.MomentumObserver(joints=" + N + ", ...) builds it."));
  cls.def(py::init([py_name](const py::object& robot, const py::object& gain,
                             const py::object& inertia, const py::object& dt,
                             const py::object& joints) {
            check_joints(joints, n, py_name);
            if (!robot.is_none()) {
              raise_error("robot= gives the Delta's own model; an observer of joints=" +
                              std::to_string(n) + " takes M, C and G in step(), so give "
                              "inertia= (or leave out joints= for the Delta's model)",
                          "robot");
            }
            Cfg c;
            c.gain = per_entry<n>(gain, "gain");
            const JVec i = joint_inertias<n>(py::none(), inertia);
            const double t = to_number(dt, "dt");
            raise_if_invalid(F::validate(c, i, t));
            return F(c, i, t);
          }),
          py::arg("robot") = py::none(), py::kw_only(), py::arg("gain") = Cfg().gain(0),
          py::arg("inertia") = py::none(), py::arg("dt") = kPaperSampleTime,
          py::arg("joints") = py::none(),
          keep("gain: K_O [1/s], one number or " + vec + "; inertia: the nominal I_j [kg m^2] "
               "of zeta = tau - I theta'' (eq. 2), one number or " + vec + " (the Table 2 "
               "robot's on every joint by default); dt: sample time T [s]; joints: " + N +
               ". Raises deltaest.Error naming a bad value."));
  def_init_diagnosis(cls, py_name,
                     {Param("robot"), Param("gain", Param::kKeyword),
                      Param("inertia", Param::kKeyword), Param("dt", Param::kKeyword),
                      Param("joints", Param::kKeyword)});
  cls.def(
          "step",
          [py_name](F& o, const py::object& dtheta, const py::object& tau, const py::object& M,
                    const py::object& C, const py::object& G) {
            const JMat mv = to_matrix<n, n>(M, "M");
            check_model_step<F>(
                o.step(to_vector<n>(dtheta, "dtheta"), to_vector<n>(tau, "tau"), mv,
                       to_matrix<n, n>(C, "C"), to_vector<n>(G, "G")),
                py_name + ".step", mv);
            return to_numpy(o.estimate());
          },
          py::arg("dtheta"), py::arg("tau"), py::arg("M"), py::arg("C"), py::arg("G"),
          keep("One sample with the model evaluated at the measurement: dtheta [rad/s] at t_k, "
               "tau held over [t_(k-1), t_k] [N m], the mass matrix M(theta_k) [kg m^2], the "
               "Coriolis matrix C(theta_k, dtheta_k) (with dM/dt = C + C^T) and the gravity "
               "torque G(theta_k) [N m]; vectors " + vec + ", matrices " + mat + ". Returns "
               "zeta_hat " + vec + " [N m]. Raises deltaest.Error (state unchanged) for a "
               "wrong shape, a non-finite value, or an M that is not symmetric positive "
               "definite."))
      .def(
          "step_products",
          [py_name](F& o, const py::object& dtheta, const py::object& tau, const py::object& M,
                    const py::object& c_dtheta, const py::object& ct_dtheta,
                    const py::object& G) {
            const JMat mv = to_matrix<n, n>(M, "M");
            check_model_step<F>(
                o.step_products(to_vector<n>(dtheta, "dtheta"), to_vector<n>(tau, "tau"), mv,
                                to_vector<n>(c_dtheta, "c_dtheta"),
                                to_vector<n>(ct_dtheta, "ct_dtheta"), to_vector<n>(G, "G")),
                py_name + ".step_products", mv);
            return to_numpy(o.estimate());
          },
          py::arg("dtheta"), py::arg("tau"), py::arg("M"), py::arg("c_dtheta"),
          py::arg("ct_dtheta"), py::arg("G"),
          keep("As step, with C given through its products with dtheta: c_dtheta = C dtheta "
               "and ct_dtheta = C^T dtheta [N m], " + vec + "."))
      .def("skip", &F::skip,
           "A sample without dtheta or the model: r and zeta_hat held; the next step records "
           "the momentum afresh.")
      .def("reset", &F::reset, "Back to rest: the next step starts the observer again.")
      .def_property_readonly(
          "estimate", [](const F& o) { return to_numpy(o.estimate()); },
          keep("zeta_hat after the last step, " + vec + " [N m]."))
      .def_property_readonly(
          "residual", [](const F& o) { return to_numpy(o.residual()); },
          keep("The residual r, the estimate of the unmodelled joint torque d, " + vec +
               " [N m]."))
      .def_property_readonly(
          "momentum", [](const F& o) { return to_numpy(o.momentum()); },
          keep("The generalised momentum p = M dtheta of the last step, " + vec +
               " [kg m^2/s]."))
      .def_property_readonly(
          "poles", [](const F& o) { return to_numpy(o.poles()); },
          keep("The discrete poles exp(-K_O T) of the residual, " + vec + "."))
      .def_property_readonly(
          "gain", [](const F& o) { return to_numpy(o.config().gain); },
          keep("K_O, " + vec + " [1/s]."))
      .def_property_readonly(
          "config", [](const F& o) { return o.config(); }, "A copy of the configuration.")
      .def_property_readonly("dt", &F::dt, "Sample time T [s].")
      .def("__repr__", [](const F& o) {
        return "MomentumObserver(gain=" + vector_repr(o.config().gain) +
               ", joints=" + std::to_string(n) + ", inertia=" + vector_repr(o.inertias()) +
               ", dt=" + float_repr(o.dt()) + ")";
      });
  def_joint_properties(cls);
  if constexpr (n == kJoints) {  // a new class, not the Delta's: the per-joint Ī as for any N
    cls.def_property_readonly(
        "inertia", [](const F& o) { return to_numpy(o.inertias()); },
        "Nominal inertia I_j of every joint, shape (3,) [kg m^2].");
  }
  def_copy_and_pickle(
      cls,
      [](const F& o) {
        const auto s = o.state();
        return py::make_tuple(o.config(), to_numpy(o.inertias()), o.dt(), to_numpy(s.residual),
                              to_numpy(s.momentum), to_numpy(s.beta), to_numpy(s.estimate),
                              s.started);
      },
      [](const py::tuple& t) {
        F o(t[0].cast<Cfg>(), from_numpy<JVec>(t[1], "inertia"), t[2].cast<double>());
        typename F::State s;
        s.residual = from_numpy<JVec>(t[3], "residual");
        s.momentum = from_numpy<JVec>(t[4], "momentum");
        s.beta = from_numpy<JVec>(t[5], "beta");
        s.estimate = from_numpy<JVec>(t[6], "estimate");
        s.started = t[7].cast<bool>();
        check(o.restore(s), "restoring the momentum observer state");
        return o;
      });
}

/// The ESO of `n` joints as the class "Eso" (three) or "Eso<n>", and its configuration.
template <int n>
void bind_eso(py::module_& m) {
  using EsoCfg = EsoConfig<double, n>;
  using EsoD = Eso<double, n>;
  using JVec = typename EsoD::JVec;
  constexpr bool delta = n == kJoints;
  const std::string N = std::to_string(n), py_name = class_name("Eso", n);
  ConfigClass<EsoCfg>(m, keep(class_name("EsoConfig", n)),
                      keep("Tuning of the ESO (default: docs/estimators.md). The nominal inertia "
                           "and the sample time are the observer's, not the tuning's. joints= "
                           "gives the size for that many joints (" +
                           std::string(kCompiledJoints) + "; 3 by default, the Delta's)."))
      .template vector<n>("bandwidth", &EsoCfg::bandwidth,
                          keep("Observer bandwidths omega_o [rad/s], one number or shape (" + N +
                               ",); > 0."))
      .joints(n, "EsoConfig")
      .finish();
  py::class_<EsoD> cls(
      m, keep(py_name),
      keep("Linear extended state observer per joint on I theta'' + zeta = tau (Gao's "
           "bandwidth parameterisation, b0 = 1/I: all three error poles at exp(-omega_o T)), "
           "current-observer form, theta measured (docs/estimators.md, ESO)." +
           (delta ? std::string()
                  : " This class is for " + N + " joints: deltaest.Eso(joints=" + N +
                        ", ...) builds it.")));
  cls.def(py::init([py_name](const py::object& bandwidth, const py::object& robot,
                             const py::object& inertia, const py::object& dt,
                             const py::object& joints) {
            check_joints(joints, n, py_name);
            EsoCfg c;
            c.bandwidth = per_entry<n>(bandwidth, "bandwidth");
            return build_estimator<EsoD>(c, robot, inertia, to_number(dt, "dt"));
          }),
          py::arg("bandwidth") = EsoCfg().bandwidth(0), py::kw_only(),
          py::arg("robot") = py::none(), py::arg("inertia") = py::none(),
          py::arg("dt") = kPaperSampleTime, py::arg("joints") = py::none(),
          keep("bandwidth: omega_o [rad/s], one number or shape (" + N + ",); the nominal "
               "inertia I from robot= (a DeltaRobot, three joints only), or inertia= (one "
               "number; for joints != 3 also one per joint) for a robot that is not a Delta, "
               "else from the Table 2 robot; dt: sample time T [s]; joints: the number of "
               "joints (" +
               std::string(kCompiledJoints) + "). Raises deltaest.Error naming a bad value."));
  def_init_diagnosis(cls, py_name, estimator_params(Param("bandwidth")));
  cls.def(
          "step",
          [py_name](EsoD& o, const py::object& theta, const py::object& tau) {
            const JVec th = to_vector<n>(theta, "theta");
            const JVec t = to_vector<n>(tau, "tau");
            check(o.step(th, t), py_name + ".step");
            return to_numpy(o.estimate());
          },
          py::arg("theta"), py::arg("tau"),
          keep("One sample: theta measured at t_k [rad], tau held over [t_(k-1), t_k] [N m], "
               "each shape (" + N + ",). Returns zeta_hat, shape (" + N + ",) [N m]."))
      .def(
          "predict",
          [py_name](EsoD& o, const py::object& tau) {
            check(o.predict(to_vector<n>(tau, "tau")), py_name + ".predict", "tau");
            return to_numpy(o.estimate());
          },
          py::arg("tau"),
          keep("A sample without theta: prediction only with tau held over the last interval, "
               "shape (" + N + ",) [N m]. Returns zeta_hat."))
      .def("reset", &EsoD::reset, "Back to rest: the next step starts the observer again.")
      .def_property_readonly(
          "estimate", [](const EsoD& o) { return to_numpy(o.estimate()); },
          keep("zeta_hat after the last step, shape (" + N + ",) [N m]."))
      .def_property_readonly(
          "x",
          [](const EsoD& o) {
            Eigen::Matrix<double, 3 * n, 1> x;
            x.template head<n>() = o.theta();
            x.template segment<n>(n) = o.dtheta();
            x.template tail<n>() = o.estimate();
            return to_numpy(x);
          },
          keep("[theta_hat (rad), dtheta_hat (rad/s), zeta_hat (N m)], shape (" +
               std::to_string(3 * n) + ",), the AKF's layout."))
      .def(
          "gain",
          [](const EsoD& o, const py::object& joint) {
            const long long j = to_integer(joint, "joint", 0, n - 1);
            return to_numpy(o.gain(static_cast<int>(j)));
          },
          py::arg("joint"),
          keep("The current-observer gain L = [l_theta, l_dtheta, l_zeta] of joint 0 ... " +
               std::to_string(n - 1) + ", shape (3,)."))
      .def_property_readonly(
          "transition", [](const EsoD& o) { return to_numpy(o.transition()); },
          "The transition matrix Phi of one joint's [theta, dtheta, zeta], shape (3, 3) (of "
          "joint 0, where the joints' inertias differ).")
      .def_property_readonly(
          "bandwidth", [](const EsoD& o) { return to_numpy(o.config().bandwidth); },
          keep("omega_o, shape (" + N + ",) [rad/s]."))
      .def_property_readonly(
          "config", [](const EsoD& o) { return o.config(); }, "A copy of the configuration.")
      .def_property_readonly("dt", &EsoD::dt, "Sample time T [s].")
      .def("__repr__", [](const EsoD& o) {
        return "Eso(bandwidth=" + vector_repr(o.config().bandwidth) +
               (delta ? std::string() : ", joints=" + std::to_string(n)) +
               ", inertia=" + vector_repr(o.inertias()) + ", dt=" + float_repr(o.dt()) + ")";
      });
  def_joint_properties(cls);
  def_copy_and_pickle(
      cls,
      [](const EsoD& o) {
        const auto s = o.state();
        return py::make_tuple(o.config(), to_numpy(o.inertias()), o.dt(), to_numpy(s.theta),
                              to_numpy(s.dtheta), to_numpy(s.estimate), s.started);
      },
      [](const py::tuple& t) {
        // The inertia: one number in the pickles of earlier versions, one per joint now.
        EsoD o(t[0].cast<EsoCfg>(), JVec(per_entry<n>(t[1], "inertia")), t[2].cast<double>());
        typename EsoD::State s;
        s.theta = from_numpy<JVec>(t[3], "theta");
        s.dtheta = from_numpy<JVec>(t[4], "dtheta");
        s.estimate = from_numpy<JVec>(t[5], "estimate");
        s.started = t[6].cast<bool>();
        check(o.restore(s), "restoring the ESO state");
        return o;
      });
}

void bind_model_aided_akf(py::module_& m) {
  using AkfCfg = AkfConfig<double>;
  py::class_<Maa> cls(m, "ModelAidedAkf",
                      "The paper's AKF with the known part of zeta predicted from the robot model "
                      "(the rigid-body terms, and friction when a Friction model is given), so "
                      "that its random walk follows only what the model leaves out "
                      "(docs/estimators.md, Model-aided AKF).");
  cls.def(py::init([](const AkfCfg& config, const py::object& robot, const py::object& friction,
                      const py::object& dt) {
            const Robot r = robot_of(robot);
            const Friction<double>* f = friction_of(friction);
            const double t = to_number(dt, "dt");
            raise_if_invalid(Maa::validate(config, r, t));
            return Maa(config, r, t, f);
          }),
          py::arg("config") = AkfCfg(), py::kw_only(), py::arg("robot") = py::none(),
          py::arg("friction") = py::none(), py::arg("dt") = kPaperSampleTime,
          "config: the AKF's tuning (an AkfConfig, Table 4 by default); robot: the model (a "
          "DeltaRobot; None for the Table 2 robot), whose nominal inertia is the AKF's I; "
          "friction: a Friction model whose torque is predicted too, or None; dt: sample time "
          "T [s]. Raises deltaest.Error naming a bad value.");
  def_init_diagnosis(
      cls, "ModelAidedAkf",
      {Param("config", Param::kPositional,
             [](const py::handle& v) { require_akf_config<kJoints>(v, ""); },
             py::type::of<AkfCfg>()),
       Param("robot", Param::kKeyword), Param("friction", Param::kKeyword),
       Param("dt", Param::kKeyword)},
      {{"joints", "the model-aided AKF uses the Delta's model: three joints only"}});
  cls.def(
          "step",
          [](Maa& o, const py::object& z, const py::object& u) {
            const MeasVec<double> zv = to_vector<kMeasurements>(z, "z");
            const Vec3<double> uv = to_vec3(u, "u");
            check(o.step(zv, uv), "ModelAidedAkf.step", "z");
            return to_numpy(o.estimate());
          },
          py::arg("z"), py::arg("u"),
          "One sample: z = [theta, dtheta] measured at t_k, shape (6,) [rad, rad/s]; u = the "
          "torque held over [t_(k-1), t_k], shape (3,) [N m]. Returns zeta_hat = zeta_m + "
          "zeta_r_hat, shape (3,) [N m]. Raises deltaest.Error (state unchanged) for a wrong "
          "shape, a non-finite input, a failed factorisation or a posterior the model cannot "
          "evaluate.")
      .def(
          "predict",
          [](Maa& o, const py::object& u) {
            check(o.predict(to_vec3(u, "u")), "ModelAidedAkf.predict", "u");
            return to_numpy(o.estimate());
          },
          py::arg("u"),
          "A dropped sample: the inner AKF predicts only, the model is evaluated at the "
          "prediction; u = the torque held over the last interval, shape (3,) [N m]. Returns "
          "zeta_hat.")
      .def("reset", &Maa::reset, "Back to the AKF's initial values; the model part to zero.")
      .def_property_readonly(
          "estimate", [](const Maa& o) { return to_numpy(o.estimate()); },
          "zeta_hat after the last step, shape (3,) [N m].")
      .def_property_readonly(
          "model_part", [](const Maa& o) { return to_numpy(o.model_part()); },
          "zeta_m of the last step, the part of zeta the model predicts, shape (3,) [N m].")
      .def_property_readonly(
          "remainder", [](const Maa& o) { return to_numpy(o.remainder()); },
          "zeta_r_hat, the inner AKF's estimate of what the model leaves out, shape (3,) [N m].")
      .def_property_readonly(
          "x", [](const Maa& o) { return to_numpy(o.akf().x()); },
          "The inner AKF's state [theta, dtheta, zeta_r], shape (9,).")
      .def_property_readonly(
          "P", [](const Maa& o) { return to_numpy(o.akf().P()); },
          "The inner AKF's estimation error covariance, shape (9, 9).")
      .def_property_readonly(
          "config", [](const Maa& o) { return o.config(); }, "A copy of the AKF's configuration.")
      .def_property_readonly(
          "robot", [](const Maa& o) { return o.robot(); }, "A copy of the robot model.")
      .def_property_readonly(
          "friction",
          [](const Maa& o) -> py::object {
            return o.has_friction() ? py::cast(o.friction()) : py::none();
          },
          "A copy of the friction model, or None.")
      .def_property_readonly("has_friction", &Maa::has_friction,
                             "Whether a friction model is predicted.")
      .def_property_readonly("inertia", &Maa::inertia, "Nominal inertia I of the robot [kg m^2].")
      .def_property_readonly("dt", &Maa::dt, "Sample time T [s].")
      .def_property_readonly(
          "guarded_samples", [](const Maa& o) { return o.akf().guarded_samples(); },
          "The inner AKF's Akf.guarded_samples: accepted steps since construction or reset() "
          "in which eq. (14)'s R(k) was not positive definite and the safeguard's biased "
          "estimate was used (a diagnostic, not part of the state).")
      .def("__repr__", [](const Maa& o) {
        return "ModelAidedAkf(" + repr_of(py::cast(o.config())) +
               ", robot=" + repr_of(py::cast(o.robot())) + ", friction=" +
               (o.has_friction() ? repr_of(py::cast(o.friction())) : std::string("None")) +
               ", dt=" + float_repr(o.dt()) + ")";
      });
  def_copy_and_pickle(
      cls,
      [](const Maa& o) {
        const auto s = o.state();
        return py::make_tuple(o.config(), o.robot(),
                              o.has_friction() ? py::cast(o.friction()) : py::none(), o.dt(),
                              akf_state_tuple(s.akf), to_numpy(s.w), to_numpy(s.n),
                              to_numpy(s.model_part), to_numpy(s.estimate));
      },
      [](const py::tuple& t) {
        const Friction<double>* f = friction_of(t[2]);
        Maa o(t[0].cast<AkfCfg>(), t[1].cast<Robot>(), t[3].cast<double>(), f);
        typename Maa::State s;
        s.akf = akf_state_from(t[4].cast<py::tuple>());
        s.w = from_numpy<Mat3<double>>(t[5], "w");
        s.n = from_numpy<Vec3<double>>(t[6], "n");
        s.model_part = from_numpy<Vec3<double>>(t[7], "model_part");
        s.estimate = from_numpy<Vec3<double>>(t[8], "estimate");
        check(o.restore(s), "restoring the model-aided AKF state");
        return o;
      });
}

}  // namespace

void bind_observers(py::module_& m) {
  ConfigClass<MoCfg>(m, "MomentumObserverConfig",
                     "Tuning of the momentum observer (default: docs/estimators.md). The robot "
                     "and the sample time are the observer's, not the tuning's. joints= gives "
                     "the size for that many joints (1, 3, 6; 3 by default, the Delta's).")
      .vector<kJoints>("gain", &MoCfg::gain,
                       "Observer gains K_O [1/s], one number or shape (3,); > 0.")
      .joints(kJoints, "MomentumObserverConfig")
      .finish();
  bind_momentum_observer(m);
  bind_joint_momentum<1>(m);
  bind_joint_momentum<kJoints>(m);
  bind_joint_momentum<6>(m);
  dispatch_on_joints(m.attr("MomentumObserverConfig"), joint_classes(m, "MomentumObserverConfig"));
  dispatch_on_joints(m.attr("MomentumObserver"), joint_classes(m, "MomentumObserver", true));
  bind_eso<1>(m);
  bind_eso<kJoints>(m);
  bind_eso<6>(m);
  dispatch_on_joints(m.attr("EsoConfig"), joint_classes(m, "EsoConfig"));
  dispatch_on_joints(m.attr("Eso"), joint_classes(m, "Eso"));
  bind_model_aided_akf(m);
}

}  // namespace deltaest::python
