// module.cpp — the deltaest._core extension module: one bind_<area>() per area.
#include <pybind11/native_enum.h>
#include <pybind11/pybind11.h>

#include "deltaest/status.hpp"

#include "deltaest/version.hpp"

namespace py = pybind11;

namespace deltaest::python {
void bind_model(py::module_& m);
void bind_estimation(py::module_& m);
void bind_observers(py::module_& m);
void bind_batch(py::module_& m);  // after bind_estimation and bind_observers: adds run()
void bind_simulation(py::module_& m);
}  // namespace deltaest::python

PYBIND11_MODULE(_core, m) {
  m.doc() = "deltaest C++ core: Delta robot model, disturbance estimators, closed-loop simulator";
  m.attr("__version__") = DELTAEST_VERSION;
  py::native_enum<deltaest::Status>(m, "Status", "enum.IntEnum",
                                    "Outcome of a step or model evaluation (deltaest::Status); "
                                    "deltaest.Error.status holds one.")
      .value("OK", deltaest::Status::kOk)
      .value("NON_FINITE_INPUT", deltaest::Status::kNonFiniteInput)
      .value("UNREACHABLE", deltaest::Status::kUnreachable)
      .value("SINGULAR", deltaest::Status::kSingular)
      .value("NUMERICAL_FAILURE", deltaest::Status::kNumericalFailure)
      .value("INVALID_CONFIG", deltaest::Status::kInvalidConfig)
      .value("INVALID_INPUT", deltaest::Status::kInvalidInput)
      .finalize();
  deltaest::python::bind_model(m);
  deltaest::python::bind_estimation(m);
  deltaest::python::bind_observers(m);
  deltaest::python::bind_batch(m);
  deltaest::python::bind_simulation(m);
}
