// convert.hpp — NumPy ↔ fixed-size Eigen conversion with the checks every binding shares.
// Wrong shapes and non-finite values raise deltaest.Error (a ValueError) naming the argument.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "deltaest/status.hpp"
#include "errors.hpp"
#include "deltaest/types.hpp"

namespace deltaest::python {

namespace py = pybind11;

/// `obj` as a T, or deltaest.Error "<name> must be <what>, got <repr_of(obj)>" (pybind11's own
/// cast error names neither the argument nor the value).
template <typename T>
T cast_or_raise(const py::handle& obj, const std::string& name, const char* what) {
  try {
    return obj.cast<T>();
  } catch (const py::cast_error&) {
    raise_error(name + " must be " + what + ", got " + repr_of(obj), name);
  }
}

/// Converts an array-like of exactly `Rows` finite numbers into a fixed-size vector.
template <int Rows>
Eigen::Matrix<double, Rows, 1> to_vector(const py::handle& obj, const char* name) {
  py::array_t<double, py::array::c_style | py::array::forcecast> arr;
  try {
    arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
    arr = py::array_t<double, py::array::c_style | py::array::forcecast>();
  }
  if (!arr) {
    raise_error(std::string(name) + " must be an array of numbers, got " + repr_of(obj), name);
  }
  if (arr.ndim() != 1 || arr.shape(0) != Rows) {
    std::string shape = "(";
    for (py::ssize_t d = 0; d < arr.ndim(); ++d) {
      shape += std::to_string(arr.shape(d)) + (d + 1 < arr.ndim() ? ", " : "");
    }
    shape += arr.ndim() == 1 ? ",)" : ")";
    raise_error(std::string(name) + " must have shape (" + std::to_string(Rows) + ",), got " +
                    shape,
                name);
  }
  Eigen::Matrix<double, Rows, 1> v;
  for (int i = 0; i < Rows; ++i) v(i) = arr.at(i);
  if (!v.allFinite()) {
    raise_error(std::string(name) + " must be finite, got " + repr_of(obj), name,
                Status::kNonFiniteInput);
  }
  return v;
}

inline Vec3<double> to_vec3(const py::handle& obj, const char* name) { return to_vector<3>(obj, name); }

/// Raises deltaest.Error with `what`, the status description and `.status` unless `status` is
/// kOk; `field` names the argument at fault where one is.
inline void check(Status status, const std::string& what, const std::string& field = "") {
  if (status != Status::kOk) raise_error(what + ": " + to_string(status), field, status);
}

/// Copies a fixed-size Eigen matrix or vector into a new float64 NumPy array.
template <typename Derived>
py::array_t<double> to_numpy(const Eigen::MatrixBase<Derived>& m) {
  using Plain = typename Derived::PlainObject;
  const Plain value = m;
  if constexpr (Plain::ColsAtCompileTime == 1) {
    py::array_t<double> out(static_cast<py::ssize_t>(value.rows()));
    for (Eigen::Index i = 0; i < value.rows(); ++i) out.mutable_at(i) = value(i);
    return out;
  } else {
    py::array_t<double> out({static_cast<py::ssize_t>(value.rows()),
                             static_cast<py::ssize_t>(value.cols())});
    for (Eigen::Index i = 0; i < value.rows(); ++i)
      for (Eigen::Index j = 0; j < value.cols(); ++j) out.mutable_at(i, j) = value(i, j);
    return out;
  }
}

}  // namespace deltaest::python
