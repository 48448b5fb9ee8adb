// deltaest.hpp — umbrella header: the whole deltaest C++ API.
#pragma once

#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#include "deltaest/version.hpp"

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"
#include "deltaest/model/params.hpp"

#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"

#include "deltaest/control/adaptive_gain.hpp"
#include "deltaest/control/control_loop.hpp"
#include "deltaest/control/pd_controller.hpp"

#include "deltaest/simulation/noise.hpp"
#include "deltaest/simulation/plant.hpp"
#include "deltaest/simulation/simulator.hpp"
#include "deltaest/simulation/trajectory.hpp"
