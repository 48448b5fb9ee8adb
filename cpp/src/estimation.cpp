// estimation.cpp — explicit instantiations of the estimators (AKF, decoupled AKF, LFDM, AMB)
// for double and float.
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"

namespace deltaest {

template struct AkfConfig<double>;
template struct AkfConfig<float>;
template class Akf<double>;
template class Akf<float>;
template class AkfDecoupled<double>;
template class AkfDecoupled<float>;
template struct LfdmConfig<double>;
template struct LfdmConfig<float>;
template class Lfdm<double>;
template class Lfdm<float>;
template class Amb<double>;
template class Amb<float>;

}  // namespace deltaest
