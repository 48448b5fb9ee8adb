// estimation_joints.cpp — explicit instantiations of the estimators that need no Delta kinematics
// (AKF, decoupled AKF, LFDM) for N = 1 and 6 joints, in double and float; the Delta's N = 3:
// estimation.cpp. A translation unit of its own, so that a build compiles the two in parallel.
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/lfdm.hpp"

namespace deltaest {

template struct AkfConfig<double, 1>;
template struct AkfConfig<double, 6>;
template struct AkfConfig<float, 1>;
template struct AkfConfig<float, 6>;
template class Akf<double, detail::kJosephUpdate<double>, 1>;
template class Akf<double, detail::kJosephUpdate<double>, 6>;
template class Akf<float, detail::kJosephUpdate<float>, 1>;
template class Akf<float, detail::kJosephUpdate<float>, 6>;
template class AkfDecoupled<double, detail::kJosephUpdate<double>, 1>;
template class AkfDecoupled<double, detail::kJosephUpdate<double>, 6>;
template class AkfDecoupled<float, detail::kJosephUpdate<float>, 1>;
template class AkfDecoupled<float, detail::kJosephUpdate<float>, 6>;
template struct LfdmConfig<double, 1>;
template struct LfdmConfig<double, 6>;
template struct LfdmConfig<float, 1>;
template struct LfdmConfig<float, 6>;
template class Lfdm<double, 1>;
template class Lfdm<double, 6>;
template class Lfdm<float, 1>;
template class Lfdm<float, 6>;

}  // namespace deltaest
