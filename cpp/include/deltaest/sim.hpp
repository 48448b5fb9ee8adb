// sim.hpp — umbrella header of the simulation library (CMake target deltaest::sim): the core
// (deltaest.hpp) and the experiment around it: plant, trajectories, noise, sensors, faults,
// simulate().
#pragma once

#include "deltaest/deltaest.hpp"
#include "deltaest/format.hpp"

#include "deltaest/simulation/delay_line.hpp"
#include "deltaest/simulation/drive.hpp"
#include "deltaest/simulation/faults.hpp"
#include "deltaest/simulation/noise.hpp"
#include "deltaest/simulation/plant.hpp"
#include "deltaest/simulation/sensors.hpp"
#include "deltaest/simulation/simulator.hpp"
#include "deltaest/simulation/trajectory.hpp"
