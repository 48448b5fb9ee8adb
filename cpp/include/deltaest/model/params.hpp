// params.hpp — physical parameters of the Delta robot (paper Table 2) and its joint friction
// (Table 3). Plain aggregates with the paper's defaults; validate() runs once, at configuration.
#pragma once

#include <utility>

#include "deltaest/config_error.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// Sample time T of the paper's experiments (Section 6) [s]: the default of every estimator,
/// the controller and the control loop.
inline constexpr double kPaperSampleTime = 1e-3;

/// Geometry and inertia of the 3-DoF Delta robot. Units: m, kg, kg·m², m/s². Defaults: Table 2.
template <typename Scalar>
struct DeltaParams {
  Scalar f = Scalar(0.1);      ///< radius of the fixed platform [m]
  Scalar r = Scalar(0.055);    ///< radius of the moving platform [m]
  Scalar la = Scalar(0.18);    ///< length of link a, the actuated arm [m]
  Scalar lb = Scalar(0.435);   ///< length of link b, the forearm [m]
  Scalar mp = Scalar(0.196);   ///< mass of the moving platform [kg]
  Scalar me = Scalar(0.024);   ///< elbow mass [kg]
  Scalar mb = Scalar(0.055);   ///< mass of link b [kg]
  Scalar ma = Scalar(0.190);   ///< mass of link a [kg]
  Scalar im = Scalar(81.6e-3); ///< actuator inertia [kg·m²]
  Scalar kg = Scalar(0.01);    ///< gear ratio constant [-]
  Scalar g = Scalar(9.8);      ///< gravity acceleration [m/s²]

  /// ok() when the parameters describe an assemblable robot, otherwise the first bad field.
  ConfigError validate() const noexcept {
    const std::pair<const char*, Scalar> fields[] = {
        {"f", f},   {"r", r},   {"la", la}, {"lb", lb}, {"mp", mp}, {"me", me},
        {"mb", mb}, {"ma", ma}, {"im", im}, {"kg", kg}, {"g", g}};
    for (const auto& [name, value] : fields) {
      if (!detail::is_positive(value)) {
        return detail::invalid(name, double(value), detail::kPositive);
      }
    }
    if (!(f > r)) {
      return detail::invalid("f", double(f), "greater than the moving-platform radius r");
    }
    if (!(lb > la)) {
      return detail::invalid("lb", double(lb),
                             "greater than the arm length la (for the working branch to exist)");
    }
    return {};
  }
};

/// Joint friction model of eq. (36), one coefficient per joint. Defaults: Table 3.
template <typename Scalar>
struct FrictionParams {
  Vec3<Scalar> gamma1 = Vec3<Scalar>(Scalar(0.7), Scalar(0.6), Scalar(5));  ///< Stribeck [N·m]
  Vec3<Scalar> gamma2 = Vec3<Scalar>::Constant(Scalar(10));                  ///< [s/rad]
  Vec3<Scalar> gamma3 = Vec3<Scalar>::Constant(Scalar(10));                  ///< [s/rad]
  Vec3<Scalar> gamma4 = Vec3<Scalar>(Scalar(0.6), Scalar(0.5), Scalar(0.4)); ///< Coulomb [N·m]
  Vec3<Scalar> gamma5 = Vec3<Scalar>(Scalar(50), Scalar(100), Scalar(10));   ///< [s/rad]
  Vec3<Scalar> gamma6 = Vec3<Scalar>::Constant(Scalar(0.9));                 ///< viscous [N·m·s/rad]

  /// ok() when every coefficient is finite and non-negative, otherwise the first bad one.
  ConfigError validate() const noexcept {
    return detail::first_error(
        detail::check_non_negative("gamma1", gamma1), detail::check_non_negative("gamma2", gamma2),
        detail::check_non_negative("gamma3", gamma3), detail::check_non_negative("gamma4", gamma4),
        detail::check_non_negative("gamma5", gamma5), detail::check_non_negative("gamma6", gamma6));
  }
};

}  // namespace deltaest
