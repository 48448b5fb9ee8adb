// config_class.hpp — binds a C++ configuration struct as a Python class from one list of its
// fields. The class gets: keyword construction (an unknown keyword names itself and lists the
// accepted ones; the whole object is validated once, after every keyword is set), attributes that
// convert and validate on assignment (a rejected value leaves the object as it was), ==, a repr
// that evaluates back to an equal object, pickling, copy and deepcopy, and `_fields` (the field
// names in order), from which deltaest.Scenario converts dicts to objects and back generically.
// Defaults are never written here: a default-constructed T holds them.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "convert.hpp"
#include "deltaest/config_error.hpp"
#include "deltaest/format.hpp"
#include "errors.hpp"
#include "signature.hpp"

namespace deltaest::python {

/// repr_of(float(v)): the shortest text that reads back as v.
inline std::string float_repr(double v) { return repr_of(py::float_(v)); }

/// "0.1" when every entry is equal, else "[a, b, ...]" (both read back through a vector field).
template <typename Derived>
std::string vector_repr(const Eigen::MatrixBase<Derived>& v) {
  if ((v.array() == v(0)).all()) return float_repr(v(0));
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + float_repr(v(i));
  return s + "]";
}

/// A float64 copy of `v` that cannot be written to: changing it could not change the object.
template <typename Derived>
py::array_t<double> readonly_numpy(const Eigen::MatrixBase<Derived>& v) {
  py::array_t<double> a = to_numpy(v);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

/// True for a single real number that is not a bool: a Python int or float, or a NumPy scalar
/// of an integer or floating type (np.float32 is not a subclass of float, np.int64 not of int).
inline bool is_scalar_number(const py::handle& v) {
  if (is_boolean(v)) return false;
  if (PyFloat_Check(v.ptr()) || PyLong_Check(v.ptr())) return true;
  const py::module_ np = py::module_::import("numpy");
  return py::isinstance(v, np.attr("integer")) || py::isinstance(v, np.attr("floating"));
}

/// A Python number (int, float, NumPy scalar; not bool, complex or str) as a double, or
/// deltaest.Error.
inline double to_number(const py::handle& v, const std::string& name) {
  if (!is_boolean(v) && !is_complex(v) && !py::isinstance<py::str>(v) &&
      (PyFloat_Check(v.ptr()) || PyIndex_Check(v.ptr()) ||
       py::hasattr(py::type::of(v), "__float__"))) {
    try {
      return py::float_(py::reinterpret_borrow<py::object>(v));
    } catch (const py::error_already_set&) {
    }
  }
  raise_error(name + " must be a number, got " + repr_of(v), name);
}

/// A Python integer (not bool, not float) in [lo, hi], or deltaest.Error.
inline long long to_integer(const py::handle& v, const std::string& name, long long lo,
                            long long hi) {
  const std::string what = lo == 0 ? " must be a non-negative integer" : " must be an integer";
  if (!is_boolean(v) && PyIndex_Check(v.ptr())) {
    const py::int_ i = py::reinterpret_steal<py::int_>(PyNumber_Index(v.ptr()));
    int overflow = 0;
    const long long x = PyLong_AsLongLongAndOverflow(i.ptr(), &overflow);
    if (!overflow && x >= lo && x <= hi) return x;
    if (lo != 0) {
      raise_error(name + what + " in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                      "], got " + repr_of(v),
                  name);
    }
  }
  raise_error(name + what + ", got " + repr_of(v), name);
}

/// True or False (also NumPy's bool), or deltaest.Error.
inline bool to_flag(const py::handle& v, const std::string& name) {
  if (is_boolean(v)) return py::bool_(py::reinterpret_borrow<py::object>(v));
  raise_error(name + " must be true or false, got " + repr_of(v), name);
}

/// A vector given as one number (used for every entry) or as an array-like of N numbers.
template <int N>
Eigen::Matrix<double, N, 1> per_entry(const py::handle& v, const std::string& name) {
  if (is_boolean(v)) {
    raise_error(name + " must be a number or " + std::to_string(N) + " numbers, got " + repr_of(v),
                name);
  }
  if (is_scalar_number(v)) {
    return Eigen::Matrix<double, N, 1>::Constant(to_number(v, name));
  }
  return to_vector<N>(v, name.c_str());
}

/// A name ↔ value table of a choice field.
template <typename V>
using Choices = std::vector<std::pair<const char*, V>>;

template <typename V>
std::string choice_names(const Choices<V>& choices) {
  std::string s;
  for (const auto& [name, v] : choices) s += (s.empty() ? "" : ", ") + std::string(name);
  return s;
}

/// Re-raises a deltaest.Error raised while setting field `name` of a nested object with the
/// path "<name>.<its field>" (deltaest.Error.under does the renaming).
template <typename F>
void under(const std::string& name, F&& f) {
  try {
    f();
  } catch (py::error_already_set& e) {
    const py::object cls = py::module_::import("deltaest.errors").attr("Error");
    if (!e.matches(cls)) throw;
    const py::object renamed = e.value().attr("under")(name);
    PyErr_SetObject(cls.ptr(), renamed.ptr());
    throw py::error_already_set();
  }
}

/// copy.copy, copy.deepcopy (C++ copies) and pickle (`get` returns the state, `set` rebuilds the
/// object from it) for a bound class: the whole object, state included. `__reduce__` gives every
/// pickle protocol, 0 and 1 included, what protocol 2 and up use (copyreg.__newobj__, then
/// __setstate__): object's own reduction for the old protocols would copy the C++ object
/// through its Python base and end the interpreter.
template <typename T, typename Get, typename Set>
void def_copy_and_pickle(py::class_<T>& cls, Get get, Set set) {
  cls.def("__copy__", [](const T& x) { return T(x); });
  cls.def("__deepcopy__", [](const T& x, const py::dict&) { return T(x); }, py::arg("memo"));
  cls.def(py::pickle(get, set));
  cls.def("__reduce__", [](const py::object& self) {
    return py::make_tuple(py::module_::import("copyreg").attr("__newobj__"),
                          py::make_tuple(py::type::of(self)), self.attr("__getstate__")());
  });
}

/// Raises deltaest.Error for `e` unless it is ok: the message describe(e), the field its path
/// ("n_r", "r0[2]", "controller.kp"), the status kInvalidConfig.
inline void raise_if_invalid(const ConfigError& e) {
  if (!e.ok()) raise_error(describe(e), path(e), e.status);
}

/// Raises deltaest.Error for a non-empty `why` (the validate() of a config that reports text).
inline void raise_if_invalid(const std::string& why) {
  if (!why.empty()) raise_error(why, "", Status::kInvalidConfig);
}

/// Raises deltaest.Error for what `c.validate()` finds wrong.
template <typename T>
void raise_if_invalid(const T& c) {
  raise_if_invalid(c.validate());
}

/// Hidden like pybind11's own types, which its members hold (no -Wattributes visibility warning).
template <typename T>
class __attribute__((visibility("hidden"))) ConfigClass {
 public:
  struct Field {
    std::string name;
    std::function<py::object(const T&)> get;         ///< a copy as a plain Python value
    std::function<void(T&, const py::handle&)> set;  ///< converts; deltaest.Error names the field
    std::function<bool(const T&, const T&)> equal;
    std::function<std::string(const T&)> repr;
    bool nested = false;  ///< the value is another bound configuration
    std::vector<std::string> choices;  ///< the names a choice field accepts
  };
  using Validator = std::function<void(const T&)>;     ///< raises deltaest.Error when invalid
  using Base = std::function<T(const py::kwargs&)>;    ///< the object the keywords start from

  ConfigClass(py::handle scope, const char* name, const char* doc,
              Validator validate = &raise_if_invalid<T>)
      : cls_(scope, name, doc), name_(name), state_(std::make_shared<State>()) {
    state_->validate = std::move(validate);
    state_->base = [](const py::kwargs&) { return T(); };
  }

  /// A configuration for a fixed number of joints `n`, one of the classes that the Python class
  /// `py_name` dispatches to on its keyword `joints` (dispatch_on_joints, estimator_args.hpp):
  /// the keyword `joints` is accepted and must be `n`, the read-only attribute `joints` is `n`,
  /// and the repr reads `py_name(joints=n, ...)` (no `joints=` for the Delta's three), so that
  /// it evaluates back through `py_name`. `joints` is not a field (not in `_fields`).
  ConfigClass& joints(int n, const char* py_name) {
    state_->joints = n;
    state_->repr_name = py_name;
    cls_.def_property_readonly(
        "joints", [n](const T&) { return n; }, "Number of joints N the sizes are for.");
    return *this;
  }

  /// The keywords start from base(kwargs) instead of T() (e.g. the defaults of a trajectory kind).
  ConfigClass& base(Base b) {
    state_->base = std::move(b);
    return *this;
  }

  ConfigClass& number(const char* name, double T::*m, const char* doc) {
    return add(
        name, doc, [m](const T& c) -> py::object { return py::float_(c.*m); },
        [m, n = std::string(name)](T& c, const py::handle& v) { c.*m = to_number(v, n); },
        [m](const T& a, const T& b) { return a.*m == b.*m; },
        [m](const T& c) { return float_repr(c.*m); });
  }

  template <typename I>
  ConfigClass& integer(const char* name, I T::*m, const char* doc) {
    constexpr long long lo = std::numeric_limits<I>::min();
    constexpr long long hi = static_cast<long long>(
        std::min<unsigned long long>(std::numeric_limits<I>::max(),
                                     std::numeric_limits<long long>::max()));
    return add(
        name, doc, [m](const T& c) -> py::object { return py::int_(c.*m); },
        [m, n = std::string(name)](T& c, const py::handle& v) {
          c.*m = static_cast<I>(to_integer(v, n, lo, hi));
        },
        [m](const T& a, const T& b) { return a.*m == b.*m; },
        [m](const T& c) { return std::to_string(c.*m); });
  }

  ConfigClass& flag(const char* name, bool T::*m, const char* doc) {
    return add(
        name, doc, [m](const T& c) -> py::object { return py::bool_(c.*m); },
        [m, n = std::string(name)](T& c, const py::handle& v) { c.*m = to_flag(v, n); },
        [m](const T& a, const T& b) { return a.*m == b.*m; },
        [m](const T& c) { return std::string(c.*m ? "True" : "False"); });
  }

  template <int N>
  ConfigClass& vector(const char* name, Eigen::Matrix<double, N, 1> T::*m, const char* doc) {
    return add(
        name, doc, [m](const T& c) -> py::object { return readonly_numpy(c.*m); },
        [m, n = std::string(name)](T& c, const py::handle& v) { c.*m = per_entry<N>(v, n); },
        [m](const T& a, const T& b) { return a.*m == b.*m; },
        [m](const T& c) { return vector_repr(c.*m); });
  }

  /// A field that takes one of the names of `choices`; `get` and `set` read and write the value.
  template <typename V, typename Get, typename Set>
  ConfigClass& choice(const char* name, Choices<V> choices, Get get, Set set, const char* doc) {
    const auto name_of = [choices, get](const T& c) {
      for (const auto& [n, v] : choices)
        if (v == get(c)) return std::string(n);
      return std::string("?");
    };
    add(
        name, doc, [name_of](const T& c) -> py::object { return py::str(name_of(c)); },
        [choices, set, n = std::string(name)](T& c, const py::handle& v) {
          if (py::isinstance<py::str>(v)) {
            const std::string s = v.cast<std::string>();
            for (const auto& [cn, cv] : choices) {
              if (s == cn) return set(c, cv);
            }
          }
          raise_error(n + " must be one of " + choice_names(choices) + ", got " + repr_of(v), n);
        },
        [name_of](const T& a, const T& b) { return name_of(a) == name_of(b); },
        [name_of](const T& c) { return repr_of(py::str(name_of(c))); });
    for (const auto& [n, v] : choices) state_->fields.back().choices.emplace_back(n);
    return *this;
  }

  /// Another bound configuration, given as such an object or as a dict of its keywords. Reading
  /// the attribute gives the nested object itself, so `outer.inner.key = v` changes `outer`
  /// (validated by the inner class).
  template <typename U>
  ConfigClass& nested(const char* name, U T::*m, const char* doc) {
    add(
        name, doc, [m](const T& c) -> py::object { return py::cast(c.*m); },
        [m, n = std::string(name)](T& c, const py::handle& v) {
          under(n, [&] { c.*m = to_config<U>(v, n); });
        },
        [m](const T& a, const T& b) { return equal_configs(a.*m, b.*m); },
        [m](const T& c) { return repr_of(py::cast(c.*m)); }, true);
    def_nested(name, [m](T& self) -> U& { return self.*m; }, doc);
    return *this;
  }

  /// An optional bound configuration: None, such an object or a dict (keys not given take the
  /// values of `fallback(c)`).
  template <typename U, typename Fallback>
  ConfigClass& optional(const char* name, std::optional<U> T::*m, Fallback fallback,
                        const char* doc) {
    add(
        name, doc,
        [m](const T& c) -> py::object { return c.*m ? py::cast(*(c.*m)) : py::none(); },
        [m, fallback, n = std::string(name)](T& c, const py::handle& v) {
          if (v.is_none()) {
            c.*m = std::nullopt;
            return;
          }
          if (py::isinstance<py::dict>(v)) {
            py::dict d = py::cast(fallback(c)).attr("_asdict")();
            for (const auto& [k, x] : py::reinterpret_borrow<py::dict>(v)) d[k] = x;
            under(n, [&] { c.*m = to_config<U>(d, n); });
            return;
          }
          under(n, [&] { c.*m = to_config<U>(v, n); });
        },
        [m](const T& a, const T& b) {
          return bool(a.*m) == bool(b.*m) && (!(a.*m) || equal_configs(*(a.*m), *(b.*m)));
        },
        [m](const T& c) { return c.*m ? repr_of(py::cast(*(c.*m))) : std::string("None"); }, true);
    def_nested(name, [m](T& self) -> U* { return self.*m ? &*(self.*m) : nullptr; }, doc);
    return *this;
  }

  /// A field computed from others (getter `get`, setter `set(c, value)` that raises on a bad one).
  template <typename Get, typename Set>
  ConfigClass& computed(const char* name, Get get, Set set, const char* doc) {
    return add(
        name, doc, [get](const T& c) -> py::object { return get(c); }, set,
        [get](const T& a, const T& b) { return get(a).equal(get(b)); },
        [get](const T& c) { return repr_of(get(c)); });
  }

  /// Defines the constructor, ==, repr, pickling, copying and `_fields`; returns the class for
  /// further methods.
  py::class_<T>& finish() {
    const std::shared_ptr<State> st = state_;
    const std::string cls_name = name_;
    cls_.def(py::init([st, cls_name](const py::kwargs& kw) { return st->make(cls_name, kw); }),
             ("Keyword arguments only, any subset of " + field_list() +
              "; the others keep their defaults. Raises deltaest.Error naming a bad or unknown "
              "keyword.")
                 .c_str());
    std::vector<Param> params;
    if (st->joints > 0) params.emplace_back("joints", Param::kKeyword);
    for (const Field& f : st->fields) params.emplace_back(f.name, Param::kKeyword);
    def_init_diagnosis(cls_, cls_name, std::move(params));  // positional arguments
    cls_.def("__eq__", [st](const T& a, const py::object& b) -> py::object {
      if (!py::isinstance<T>(b)) return py::reinterpret_borrow<py::object>(Py_NotImplemented);
      const T& bb = b.cast<const T&>();
      for (const Field& f : st->fields)
        if (!f.equal(a, bb)) return py::bool_(false);
      return py::bool_(true);
    });
    cls_.attr("__hash__") = py::none();
    cls_.def("__repr__", [st, cls_name](const T& c) {
      std::string s = (st->repr_name.empty() ? cls_name : st->repr_name) + "(";
      const bool joints = st->joints > 0 && st->joints != kJoints;
      if (joints) s += "joints=" + std::to_string(st->joints);
      for (std::size_t i = 0; i < st->fields.size(); ++i) {
        s += (i || joints ? ", " : "") + st->fields[i].name + "=" + st->fields[i].repr(c);
      }
      return s + ")";
    });
    cls_.def(
        "_asdict",
        [st](const T& c) {
          py::dict d;
          for (const Field& f : st->fields) d[py::str(f.name)] = f.get(c);
          return d;
        },
        "The fields as a dict (nested configurations as objects, vectors as arrays).");
    def_copy_and_pickle(
        cls_,
        [st](const T& c) {
          py::dict d;
          for (const Field& f : st->fields) d[py::str(f.name)] = f.get(c);
          return d;
        },
        [st, cls_name](const py::dict& d) {
          py::kwargs kw;
          for (const auto& [k, v] : d) kw[k] = v;
          return st->make(cls_name, kw);
        });
    py::tuple names(st->fields.size());
    for (std::size_t i = 0; i < st->fields.size(); ++i) names[i] = py::str(st->fields[i].name);
    cls_.attr("_fields") = names;
    py::list nested;
    for (const Field& f : st->fields)
      if (f.nested) nested.append(py::str(f.name));
    cls_.attr("_nested") = py::tuple(nested);
    py::dict choices;
    for (const Field& f : st->fields) {
      if (!f.choices.empty()) choices[py::str(f.name)] = py::tuple(py::cast(f.choices));
    }
    cls_.attr("_choices") = choices;
    return cls_;
  }

  /// `v` as a U: a copy of a bound U, or U(**v) for a dict (raising deltaest.Error as U does).
  template <typename U>
  static U to_config(const py::handle& v, const std::string& name) {
    if (py::isinstance<U>(v)) return v.cast<U>();
    if (py::isinstance<py::dict>(v)) {
      return py::type::of<U>()(**py::reinterpret_borrow<py::dict>(v)).template cast<U>();
    }
    const std::string type_name = py::str(py::type::of<U>().attr("__name__"));
    raise_error(name + " must be a " + type_name + " or a dict of its keys, got " + repr_of(v), name);
  }

 private:
  struct State {
    std::vector<Field> fields;
    Validator validate;
    Base base;
    int joints = 0;         ///< > 0: the keyword `joints` must equal it (joints())
    std::string repr_name;  ///< the class name of the repr, when not the class's own

    const Field* find(const std::string& key) const {
      for (const Field& f : fields)
        if (f.name == key) return &f;
      return nullptr;
    }

    T make(const std::string& cls_name, const py::kwargs& kw) const {
      for (const auto& [k, v] : kw) {
        const std::string key = py::str(k);
        if (joints > 0 && key == "joints") {
          if (to_integer(v, key, 1, 1 << 20) != joints) {
            raise_error(cls_name + " is for joints=" + std::to_string(joints) + ", got joints=" +
                            repr_of(v),
                        key);
          }
          continue;
        }
        if (!find(key)) {
          std::string accepted;
          for (const Field& f : fields) accepted += (accepted.empty() ? "" : ", ") + f.name;
          raise_error(cls_name + " got an unknown keyword " + repr_of(k) + "; accepted: " + accepted,
                      key);
        }
      }
      T c = base(kw);
      for (const auto& [k, v] : kw) {
        if (const Field* f = find(py::str(k))) f->set(c, v);
      }
      validate(c);
      return c;
    }
  };

  template <typename U>
  static bool equal_configs(const U& a, const U& b) {
    return py::cast(a).equal(py::cast(b));
  }

  std::string field_list() const {
    std::string s;
    for (const Field& f : state_->fields) s += (s.empty() ? "" : ", ") + f.name;
    return s;
  }

  template <typename Get, typename Set, typename Eq, typename Repr>
  ConfigClass& add(const char* name, const char* doc, Get get, Set set, Eq eq, Repr rep,
                   bool is_nested = false) {
    state_->fields.push_back(Field{name, get, set, eq, rep, is_nested});
    const std::shared_ptr<State> st = state_;
    const std::size_t i = st->fields.size() - 1;
    const auto setter = [st, i](T& self, const py::handle& v) {
      T c = self;
      st->fields[i].set(c, v);
      st->validate(c);
      self = c;
    };
    if (!is_nested) {
      cls_.def_property(
          name, [st, i](const T& self) { return st->fields[i].get(self); }, setter, doc);
    }
    return *this;
  }

  /// The property of a nested field: the nested object itself (kept alive by the outer one),
  /// not a copy, so that assigning to its fields changes the outer object, validated by the
  /// nested class.
  template <typename Getter>
  void def_nested(const char* name, Getter getter, const char* doc) {
    const std::shared_ptr<State> st = state_;
    const std::size_t i = st->fields.size() - 1;
    cls_.def_property(
        name, py::cpp_function(getter, py::return_value_policy::reference_internal),
        [st, i](T& self, const py::handle& v) {
          T c = self;
          st->fields[i].set(c, v);
          st->validate(c);
          self = c;
        },
        doc);
  }

  py::class_<T> cls_;
  std::string name_;
  std::shared_ptr<State> state_;
};

}  // namespace deltaest::python
