// external_plant.hpp — the plant interface simulate() drives when the robot is not the analytic
// model of eq. (1): a multibody model (the MuJoCo plant of the Python package,
// docs/simulation.md "The multibody plant") or any other simulator. The sensors, faults, drive,
// control loop and record of simulate() stay exactly as they are for the analytic plant.
//
// Invariant of an implementation: sample() describes the state reached by the last set_state()
// or step(); an implementation reports failure by throwing (std::runtime_error or, through the
// Python bindings, the Python exception), and simulate() lets it through.
#pragma once

#include "deltaest/model/params.hpp"
#include "deltaest/simulation/integrator.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// What the sensors and the record read from the plant at t_k.
struct PlantSample {
  Vec3<double> theta = Vec3<double>::Zero();    ///< joint angles θ [rad]
  Vec3<double> dtheta = Vec3<double>::Zero();   ///< joint velocities θ̇ [rad/s]
  Vec3<double> ddtheta = Vec3<double>::Zero();  ///< θ̈ under the torque held up to t_k [rad/s²]
  Vec3<double> p = Vec3<double>::Zero();        ///< platform position [m], base frame
  /// Platform acceleration [m/s²], base frame (gravity not included): what the accelerometer
  /// reads before its bandwidth, latency, bias and noise.
  Vec3<double> accel = Vec3<double>::Zero();
};

/// A simulated robot stepped one sample T at a time with the torque held (zero-order hold).
class ExternalPlant {
 public:
  virtual ~ExternalPlant() = default;
  /// Puts the robot at joint angles `theta` [rad] moving at `dtheta` [rad/s].
  virtual void set_state(const Vec3<double>& theta, const Vec3<double>& dtheta) = 0;
  /// Advances one sample T under the held joint torque `tau` [N·m].
  virtual void step(const Vec3<double>& tau) = 0;
  /// The robot becomes `params` from now on (the payload change of [drive]); the state carries
  /// over.
  virtual void set_robot(const DeltaParams<double>& params) = 0;
  /// The state, θ̈ and the platform's position and acceleration under the torque `tau` held
  /// over the interval that ends now.
  virtual PlantSample sample(const Vec3<double>& tau) = 0;
  /// The work of the integration so far (model evaluations, steps).
  virtual IntegratorStats stats() const = 0;
};

}  // namespace deltaest
