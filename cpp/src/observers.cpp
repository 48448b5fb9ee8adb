// observers.cpp — explicit instantiations of the momentum observer, the ESO and the model-aided
// AKF for double and float; the ESO and the momentum observer on the caller's model for N = 1,
// 3 (the Delta's) and 6 joints.
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"

namespace deltaest {

template struct MomentumObserverConfig<double>;
template struct MomentumObserverConfig<float>;
template struct MomentumObserverConfig<double, 1>;
template struct MomentumObserverConfig<float, 1>;
template struct MomentumObserverConfig<double, 6>;
template struct MomentumObserverConfig<float, 6>;
template class MomentumObserverN<double, 1>;
template class MomentumObserverN<double, 3>;
template class MomentumObserverN<double, 6>;
template class MomentumObserverN<float, 1>;
template class MomentumObserverN<float, 3>;
template class MomentumObserverN<float, 6>;
template class MomentumObserver<double>;
template class MomentumObserver<float>;
template struct EsoConfig<double, 1>;
template struct EsoConfig<double, 3>;
template struct EsoConfig<double, 6>;
template struct EsoConfig<float, 1>;
template struct EsoConfig<float, 3>;
template struct EsoConfig<float, 6>;
template class Eso<double, 1>;
template class Eso<double, 3>;
template class Eso<double, 6>;
template class Eso<float, 1>;
template class Eso<float, 3>;
template class Eso<float, 6>;
template class ModelAidedAkf<double>;
template class ModelAidedAkf<float>;

}  // namespace deltaest
