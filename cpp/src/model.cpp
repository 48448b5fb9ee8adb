// model.cpp — explicit instantiations of the robot model for double and float.
#include "deltaest/model/delta_robot.hpp"

namespace deltaest {

template class DeltaRobot<double>;
template class DeltaRobot<float>;

}  // namespace deltaest
