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

/// The shape of `arr` as Python writes it: "(3,)", "(2, 3)".
inline std::string shape_of(const py::array& arr) {
  std::string shape = "(";
  for (py::ssize_t d = 0; d < arr.ndim(); ++d) {
    shape += std::to_string(arr.shape(d)) + (d + 1 < arr.ndim() ? ", " : "");
  }
  return shape + (arr.ndim() == 1 ? ",)" : ")");
}

/// True for Python's bool and NumPy's (which is not a subclass of bool).
inline bool is_boolean(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return true;
  const std::string type = py::str(py::type::of(v).attr("__name__"));
  return type == "bool" || type == "bool_";
}

/// True for Python's complex and NumPy's complex scalars.
inline bool is_complex(const py::handle& v) {
  return PyComplex_Check(v.ptr()) ||
         py::isinstance(v, py::module_::import("numpy").attr("complexfloating"));
}

namespace detail {

/// The first entry of `obj` that a float64 array must not take, described for a message
/// ("True (a bool) at z[2]", "an array of dtype complex128 and shape (6,)"); empty when there is
/// none. NumPy's forcecast would turn True into 1.0, drop an imaginary part (with only a
/// ComplexWarning) and parse a string. Lists and tuples are searched entry by entry (NumPy gives
/// [True, 0.5] the dtype float64), object arrays through tolist(); anything else is left to NumPy.
inline std::string first_not_real(const py::handle& obj, const std::string& at, int depth = 0) {
  const auto found = [&](const char* what) {
    return repr_of(obj) + " (" + what + ")" + (depth > 0 ? " at " + at : std::string());
  };
  if (PyFloat_Check(obj.ptr()) || (PyLong_Check(obj.ptr()) && !PyBool_Check(obj.ptr()))) return {};
  if (depth > 32) return {};  // deeper than any array NumPy builds (or a list holding itself)
  if (py::isinstance<py::array>(obj)) {
    const py::array a = py::reinterpret_borrow<py::array>(obj);
    const char kind = a.dtype().kind();
    if (kind == 'i' || kind == 'u' || kind == 'f') return {};
    if (kind == 'O') return first_not_real(a.attr("tolist")(), at, depth + 1);
    return "an array of dtype " + std::string(py::str(a.dtype())) + " and shape " +
           shape_of(a) + (depth > 0 ? " at " + at : std::string());
  }
  if (PyList_Check(obj.ptr()) || PyTuple_Check(obj.ptr())) {
    py::ssize_t i = 0;
    for (const py::handle item : py::reinterpret_borrow<py::sequence>(obj)) {
      std::string bad = first_not_real(item, at + "[" + std::to_string(i++) + "]", depth + 1);
      if (!bad.empty()) return bad;
    }
    return {};
  }
  if (is_boolean(obj)) return found("a bool");
  if (is_complex(obj)) return found("a complex number");
  if (PyUnicode_Check(obj.ptr()) || PyBytes_Check(obj.ptr())) return found("a string");
  return {};
}

}  // namespace detail

/// deltaest.Error "<name> must be an array of real numbers, got ..." for a bool, complex or
/// string entry of `obj` (detail::first_not_real); nothing otherwise.
inline void require_real(const py::handle& obj, const char* name) {
  if (const std::string bad = detail::first_not_real(obj, name); !bad.empty()) {
    raise_error(std::string(name) + " must be an array of real numbers, got " + bad, name);
  }
}

/// `obj` as a C-contiguous float64 array, or deltaest.Error naming `name`: "must be an array
/// of real numbers" for bools, complex numbers and strings (require_real), "must be an array of
/// numbers" for what NumPy cannot convert. Ints, float32, any byte order, lists and tuples are
/// numbers.
inline py::array_t<double, py::array::c_style | py::array::forcecast> to_array(
    const py::handle& obj, const char* name) {
  using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
  require_real(obj, name);
  Array arr;
  try {
    arr = Array::ensure(obj);
  } catch (const py::error_already_set&) {
    arr = Array();
  }
  if (!arr) {
    raise_error(std::string(name) + " must be an array of numbers, got " + repr_of(obj), name);
  }
  return arr;
}

/// An array-like of finite numbers of shape (Rows,) (`Cols` = 0) or (Rows, Cols) as a fixed-size
/// vector or matrix; deltaest.Error naming `name` for another shape or a non-finite entry.
template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols == 0 ? 1 : Cols> to_fixed(const py::handle& obj,
                                                           const char* name) {
  constexpr bool vector = Cols == 0;
  constexpr int cols = vector ? 1 : Cols;
  const auto arr = to_array(obj, name);
  if (arr.ndim() != (vector ? 1 : 2) || arr.shape(0) != Rows ||
      (!vector && arr.shape(1) != Cols)) {
    raise_error(std::string(name) + " must have shape (" + std::to_string(Rows) +
                    (vector ? std::string(",") : ", " + std::to_string(Cols)) + "), got " +
                    shape_of(arr),
                name);
  }
  Eigen::Matrix<double, Rows, cols> v;
  for (int i = 0; i < Rows; ++i)
    for (int j = 0; j < cols; ++j) v(i, j) = arr.data()[i * cols + j];
  if (!v.allFinite()) {
    raise_error(std::string(name) + " must be finite, got " + repr_of(obj), name,
                Status::kNonFiniteInput);
  }
  return v;
}

/// Converts an array-like of exactly `Rows` finite numbers into a fixed-size vector.
template <int Rows>
Eigen::Matrix<double, Rows, 1> to_vector(const py::handle& obj, const char* name) {
  return to_fixed<Rows, 0>(obj, name);
}

/// Converts an array-like of shape (Rows, Cols) of finite numbers into a fixed-size matrix.
template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> to_matrix(const py::handle& obj, const char* name) {
  return to_fixed<Rows, Cols>(obj, name);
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
