// deltaest.hpp — umbrella header of the core (CMake target deltaest::deltaest): the model, the
// estimators and the controller, what runs inside a controller. The simulator: deltaest/sim.hpp.
#pragma once

#include "deltaest/config_error.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#include "deltaest/version.hpp"

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"
#include "deltaest/model/params.hpp"

#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"

#include "deltaest/control/adaptive_gain.hpp"
#include "deltaest/control/control_loop.hpp"
#include "deltaest/control/pd_controller.hpp"
