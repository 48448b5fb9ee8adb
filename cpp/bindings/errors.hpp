// errors.hpp — raising deltaest.Error (python/deltaest/errors.py) from the bindings: a ValueError
// with `.field` (the user's key or argument name) and `.status` (a deltaest.Status, or None).
#pragma once

#include <pybind11/pybind11.h>

#include <string>

#include "deltaest/status.hpp"

namespace deltaest::python {

namespace py = pybind11;

/// Raises deltaest.Error(message, field, status). `status` is None when no Status is behind it.
[[noreturn]] inline void raise_error(const std::string& message, const std::string& field,
                                     const py::object& status = py::none()) {
  const py::object cls = py::module_::import("deltaest.errors").attr("Error");
  const py::object err = cls(message, field.empty() ? py::object(py::none()) : py::str(field),
                             status);
  PyErr_SetObject(cls.ptr(), err.ptr());
  throw py::error_already_set();
}

[[noreturn]] inline void raise_error(const std::string& message, const std::string& field,
                                     Status status) {
  raise_error(message, field, py::cast(status));
}

/// repr(obj), for "got ..." in messages.
inline std::string repr_of(const py::handle& obj) { return std::string(py::repr(obj)); }

}  // namespace deltaest::python
