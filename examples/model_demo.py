"""A few lines of the Delta robot model in use: kinematics, Jacobian, dynamics, friction."""

import numpy as np

import deltaest as de

robot = de.DeltaRobot()  # paper Table 2 defaults
theta = robot.ik([0.05, -0.02, -0.42])  # platform position [m] -> joint angles [rad]
print("theta      =", theta)
print("fk(theta)  =", robot.fk(theta))
print("J          =\n", robot.jacobian(theta))
print("M(theta)   =\n", robot.mass_matrix(theta))
print("G(theta)   =", robot.gravity(theta))
print("nominal I  =", robot.nominal_inertia)
tau = robot.gravity(theta)  # holding torque
print("ddtheta at rest under tau = G:", robot.forward_dynamics(theta, np.zeros(3), tau))
print("friction at 0.1 rad/s:", de.Friction().torque([0.1, 0.1, 0.1]))
