// types.hpp — sizes and fixed-size Eigen aliases used throughout deltaest.
#pragma once

#include <Eigen/Core>

/// Placed before a loop with a small compile-time trip count, asks the compiler to unroll it
/// completely, so that fixed-size kernels (e.g. the AKF's 6×6 factorisation) become straight-line
/// code whose temporaries stay in registers. Only a hint: results do not depend on it.
#if defined(__GNUC__) || defined(__clang__)
#define DELTAEST_UNROLL _Pragma("GCC unroll 16")
#else
#define DELTAEST_UNROLL
#endif

namespace deltaest {

/// π to double precision (the value of POSIX's M_PI, which strict C++17 does not define).
inline constexpr double kPi = 3.14159265358979323846;

/// Number of actuated joints of the 3-DoF Delta robot.
inline constexpr int kJoints = 3;
/// Measurements of the AKF: joint angles and (pseudo-measured) joint velocities.
inline constexpr int kMeasurements = 2 * kJoints;
/// Extended AKF state [θ; θ̇; ζ] (paper eq. 6).
inline constexpr int kStates = 3 * kJoints;

/// The sizes of the estimators that need no Delta kinematics (Akf, AkfDecoupled, Lfdm, Eso), for
/// a robot of `N` joints: the extended state [θ; θ̇; ζ] has 3N entries, the AKF's measurement
/// [θ; θ̇] 2N. The three-joint names above are these for N = kJoints.
template <int N> inline constexpr int kStatesFor = 3 * N;
template <int N> inline constexpr int kMeasurementsFor = 2 * N;

/// A per-joint vector (angles, torques, nominal inertias) of a robot of `N` joints.
template <typename Scalar, int N> using JointVec = Eigen::Matrix<Scalar, N, 1>;

template <typename Scalar> using Vec3 = Eigen::Matrix<Scalar, kJoints, 1>;
template <typename Scalar> using Mat3 = Eigen::Matrix<Scalar, kJoints, kJoints>;
template <typename Scalar> using MeasVec = Eigen::Matrix<Scalar, kMeasurements, 1>;
template <typename Scalar> using MeasMat = Eigen::Matrix<Scalar, kMeasurements, kMeasurements>;
template <typename Scalar> using StateVec = Eigen::Matrix<Scalar, kStates, 1>;
template <typename Scalar> using StateMat = Eigen::Matrix<Scalar, kStates, kStates>;
template <typename Scalar> using GainMat = Eigen::Matrix<Scalar, kStates, kMeasurements>;

/// Tolerances that depend on the scalar type.
template <typename Scalar> struct Tolerance;
template <> struct Tolerance<double> {
  /// Relative threshold below which a configuration counts as singular (docs/conventions.md).
  static constexpr double kSingular = 1e-9;
  /// The serial (arm–forearm) test's threshold on |b_i|/(|a_i| La), the sine of the angle
  /// between forearm and arm tangent: 16√ε = 2⁻²². Near alignment IK's acos sits at a double
  /// root and FK's discriminant at zero, so angles are resolved only to about √(2ε); a smaller
  /// value is rounding noise, not a regular pose (docs/conventions.md).
  static constexpr double kSerialSingular = 0x1p-22;
};
template <> struct Tolerance<float> {
  static constexpr float kSingular = 1e-5f;
  static constexpr float kSerialSingular = 16 * 3.4526698e-4f;  ///< 16√ε, ε = 2⁻²³
};

}  // namespace deltaest
