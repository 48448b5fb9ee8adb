// params.hpp — physical parameters of the Delta robot (paper Table 2) and its joint friction
// (Table 3). Plain aggregates with the paper's defaults; validate() runs once, at configuration.
#pragma once

#include <cmath>
#include <string>

#include "deltaest/format.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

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

  /// Empty when the parameters describe an assemblable robot, otherwise what is wrong.
  std::string validate() const {
    const std::pair<const char*, Scalar> fields[] = {
        {"f", f},   {"r", r},   {"la", la}, {"lb", lb}, {"mp", mp}, {"me", me},
        {"mb", mb}, {"ma", ma}, {"im", im}, {"kg", kg}, {"g", g}};
    for (const auto& [name, value] : fields) {
      if (!std::isfinite(value) || !(value > Scalar(0))) {
        return std::string("robot parameter '") + name + "' must be finite and positive, got " +
               format_number(double(value));
      }
    }
    if (!(f > r)) {
      return "robot parameters: the fixed-platform radius f (" + format_number(double(f)) +
             ") must exceed the moving-platform radius r (" + format_number(double(r)) + ")";
    }
    if (!(lb > la)) {
      return "robot parameters: the forearm lb (" + format_number(double(lb)) +
             ") must be longer than the arm la (" + format_number(double(la)) +
             ") for the working branch to exist";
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

  /// Empty when every coefficient is finite and non-negative, otherwise what is wrong.
  std::string validate() const {
    const std::pair<const char*, const Vec3<Scalar>*> fields[] = {
        {"gamma1", &gamma1}, {"gamma2", &gamma2}, {"gamma3", &gamma3},
        {"gamma4", &gamma4}, {"gamma5", &gamma5}, {"gamma6", &gamma6}};
    for (const auto& [name, value] : fields) {
      for (int i = 0; i < kJoints; ++i) {
        const Scalar v = (*value)(i);
        if (!std::isfinite(v) || v < Scalar(0)) {
          return std::string("friction parameter '") + name + "' of joint " +
                 std::to_string(i + 1) + " must be finite and non-negative, got " +
                 format_number(double(v));
        }
      }
    }
    return {};
  }
};

}  // namespace deltaest
