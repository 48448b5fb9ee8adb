// estimation.cpp — explicit instantiations of the estimators (AKF, decoupled AKF, LFDM, AMB)
// for the Delta's three joints, in double and float; N = 1 and 6: estimation_joints.cpp.
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"

namespace deltaest {

template struct AkfConfig<double, 3>;
template struct AkfConfig<float, 3>;
template class Akf<double, detail::kJosephUpdate<double>, 3>;
template class Akf<float, detail::kJosephUpdate<float>, 3>;
template class AkfDecoupled<double, detail::kJosephUpdate<double>, 3>;
template class AkfDecoupled<float, detail::kJosephUpdate<float>, 3>;
template struct LfdmConfig<double, 3>;
template struct LfdmConfig<float, 3>;
template class Lfdm<double, 3>;
template class Lfdm<float, 3>;
template class Amb<double>;
template class Amb<float>;

}  // namespace deltaest
