// signature.hpp — a bound constructor's last overload, which takes any arguments and raises
// deltaest.Error for what made the others refuse them (pybind11's own TypeError, "incompatible
// constructor arguments", names neither the argument nor the value): a positional argument too
// many, an unknown keyword (with the accepted ones), one given twice, a required one missing, or a
// value of the wrong type (the same check, and message, as where the argument is converted).
#pragma once

#include <pybind11/pybind11.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "errors.hpp"

namespace deltaest::python {

/// One parameter of a bound constructor, in the order of its py::arg list.
struct Param {
  using Check = std::function<void(const py::handle&)>;
  enum Kind { kPositional, kRequired, kKeyword };  ///< kRequired: positional, without a default

  Param(std::string n, Kind kind = kPositional, Check c = {}, py::object keys = py::none())
      : name(std::move(n)),
        positional(kind != kKeyword),
        required(kind == kRequired),
        check(std::move(c)),
        keys_of(std::move(keys)) {}

  std::string name;
  bool positional;  ///< may be given by position (false: after py::kw_only())
  bool required;    ///< has no default
  /// Raises deltaest.Error when the value is not of the type the constructor takes (for a typed
  /// argument, which pybind11 refuses before the constructor runs); empty: any value reaches it.
  Check check;
  /// The configuration class (one with `_fields`) whose keywords a caller may have given to the
  /// constructor instead of to this parameter's value: DeltaRobot(la=0.2) for
  /// DeltaRobot(DeltaParams(la=0.2)). None: no such class.
  py::object keys_of;
};

/// The check of a parameter `name` that takes a bound T: deltaest.Error "<name> must be a <T>,
/// got <value>" for anything else.
template <typename T>
Param::Check instance_of(std::string name) {
  return [name = std::move(name)](const py::handle& v) {
    if (py::isinstance<T>(v)) return;
    const std::string type = py::str(py::type::of<T>().attr("__name__"));
    raise_error(name + " must be a " + type + ", got " + repr_of(v), name);
  };
}

/// Sentences for a name: an unknown keyword's or a missing argument's.
using Notes = std::vector<std::pair<std::string, std::string>>;

/// What a call of `cls_name`(params) with `args` and `kwargs` got wrong, as deltaest.Error.
/// `notes` adds a sentence to the error of an unknown keyword or a missing argument of that
/// name ("joints": "three joints only").
[[noreturn]] inline void diagnose_call(const std::string& cls_name,
                                       const std::vector<Param>& params, const Notes& notes,
                                       const py::args& args, const py::kwargs& kwargs) {
  const auto note_of = [&notes](const std::string& name) {
    for (const auto& [n, text] : notes)
      if (n == name) return " (" + text + ")";
    return std::string();
  };
  std::vector<const Param*> positional;
  std::string accepted, keyword_only;
  for (const Param& p : params) {
    accepted += (accepted.empty() ? "" : ", ") + p.name;
    if (p.positional) positional.push_back(&p);
    else keyword_only += (keyword_only.empty() ? "" : ", ") + p.name;
  }
  if (args.size() > positional.size()) {
    std::string names;
    for (const Param* p : positional) names += (names.empty() ? "" : ", ") + p->name;
    std::string takes = "no arguments";
    if (!params.empty() && positional.empty()) {
      takes = "keyword arguments only (" + keyword_only + ")";
    } else if (!positional.empty()) {
      takes = "at most " + std::to_string(positional.size()) + " positional argument" +
              (positional.size() > 1 ? "s" : "") + " (" + names + ")" +
              (keyword_only.empty() ? std::string() : " and " + keyword_only + " by keyword");
    }
    raise_error(cls_name + " takes " + takes + ", got " + std::to_string(args.size()) +
                    " positional: " + repr_of(args),
                "");
  }
  py::dict bound;
  for (std::size_t i = 0; i < args.size(); ++i) bound[py::str(positional[i]->name)] = args[i];
  for (const auto& [k, v] : kwargs) {
    const std::string key = py::str(k);
    bool known = false;
    for (const Param& p : params) known = known || p.name == key;
    if (!known) {
      std::string note = note_of(key);
      for (const Param& p : params) {
        if (p.keys_of.is_none() || !note.empty()) continue;
        const py::tuple fields = p.keys_of.attr("_fields");
        if (!fields.contains(k)) continue;
        // Every keyword of that class the call gave, as the value of this parameter.
        const std::string type = py::str(p.keys_of.attr("__name__"));
        std::string inner;
        for (const auto& [k2, v2] : kwargs) {
          if (fields.contains(k2)) {
            inner += (inner.empty() ? "" : ", ") + std::string(py::str(k2)) + "=" + repr_of(v2);
          }
        }
        note = " (a key of " + type + ": " + cls_name + "(" + type + "(" + inner + ")))";
      }
      raise_error(cls_name + " got an unknown keyword " + repr_of(k) + note + "; accepted: " +
                      accepted,
                  key);
    }
    if (bound.contains(k)) {
      raise_error(cls_name + " got " + key + " twice, by position and by keyword: " +
                      repr_of(bound[k]) + " and " + repr_of(v),
                  key);
    }
    bound[k] = v;
  }
  for (const Param& p : params) {
    const py::str key(p.name);
    if (!bound.contains(key)) {
      if (p.required) {
        raise_error(cls_name + " needs the argument " + p.name + note_of(p.name) + ", got none",
                    p.name);
      }
      continue;
    }
    if (p.check) p.check(bound[key]);
  }
  raise_error(cls_name + ": no constructor takes " + repr_of(args) + ", " + repr_of(kwargs), "");
}

/// Registers the diagnosing overload of `cls`'s constructor; call it after every other
/// py::init of the class (pybind11 tries the overloads in order).
template <typename T, typename... Extra>
void def_init_diagnosis(py::class_<T, Extra...>& cls, std::string cls_name,
                        std::vector<Param> params,
                        Notes notes = {}) {
  cls.def(py::init([cls_name = std::move(cls_name), params = std::move(params),
                    notes = std::move(notes)](const py::args& args,
                                              const py::kwargs& kwargs) -> T* {
            diagnose_call(cls_name, params, notes, args, kwargs);
          }),
          "Any other arguments: deltaest.Error naming the one at fault.");
}

}  // namespace deltaest::python
