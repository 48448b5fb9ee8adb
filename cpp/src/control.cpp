// control.cpp — explicit instantiations of the controller side for double and float.
#include "deltaest/control/control_loop.hpp"

namespace deltaest {

template class PdController<double>;
template class PdController<float>;
template class ControlLoop<double>;
template class ControlLoop<float>;

}  // namespace deltaest
