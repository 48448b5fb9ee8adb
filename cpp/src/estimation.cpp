// estimation.cpp — explicit instantiations of the estimators (AKF, decoupled AKF, LFDM, AMB)
// for double and float; the AKFs and the LFDM for N = 1, 3 (the Delta's) and 6 joints.
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/lfdm.hpp"

namespace deltaest {

template struct AkfConfig<double, 1>;
template struct AkfConfig<double, 3>;
template struct AkfConfig<double, 6>;
template struct AkfConfig<float, 1>;
template struct AkfConfig<float, 3>;
template struct AkfConfig<float, 6>;
template class Akf<double, detail::kJosephUpdate<double>, 1>;
template class Akf<double, detail::kJosephUpdate<double>, 3>;
template class Akf<double, detail::kJosephUpdate<double>, 6>;
template class Akf<float, detail::kJosephUpdate<float>, 1>;
template class Akf<float, detail::kJosephUpdate<float>, 3>;
template class Akf<float, detail::kJosephUpdate<float>, 6>;
template class AkfDecoupled<double, detail::kJosephUpdate<double>, 1>;
template class AkfDecoupled<double, detail::kJosephUpdate<double>, 3>;
template class AkfDecoupled<double, detail::kJosephUpdate<double>, 6>;
template class AkfDecoupled<float, detail::kJosephUpdate<float>, 1>;
template class AkfDecoupled<float, detail::kJosephUpdate<float>, 3>;
template class AkfDecoupled<float, detail::kJosephUpdate<float>, 6>;
template struct LfdmConfig<double, 1>;
template struct LfdmConfig<double, 3>;
template struct LfdmConfig<double, 6>;
template struct LfdmConfig<float, 1>;
template struct LfdmConfig<float, 3>;
template struct LfdmConfig<float, 6>;
template class Lfdm<double, 1>;
template class Lfdm<double, 3>;
template class Lfdm<double, 6>;
template class Lfdm<float, 1>;
template class Lfdm<float, 3>;
template class Lfdm<float, 6>;
template class Amb<double>;
template class Amb<float>;

}  // namespace deltaest
