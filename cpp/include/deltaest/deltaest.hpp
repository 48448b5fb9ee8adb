// deltaest.hpp — umbrella header: the whole deltaest C++ API.
#pragma once

#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#include "deltaest/version.hpp"

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/model/friction.hpp"
#include "deltaest/model/params.hpp"
