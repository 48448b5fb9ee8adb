// observers.cpp — explicit instantiations of the momentum observer, the ESO and the model-aided
// AKF for double and float.
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"

namespace deltaest {

template struct MomentumObserverConfig<double>;
template struct MomentumObserverConfig<float>;
template class MomentumObserver<double>;
template class MomentumObserver<float>;
template struct EsoConfig<double>;
template struct EsoConfig<float>;
template class Eso<double>;
template class Eso<float>;
template class ModelAidedAkf<double>;
template class ModelAidedAkf<float>;

}  // namespace deltaest
