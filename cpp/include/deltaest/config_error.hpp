// config_error.hpp — what a configuration check found wrong: a status, the field, its entry and
// the offending value, all in static storage (no std::string), so that firmware built without
// exceptions can report a bad configuration. Host code turns it into text with describe()
// (format.hpp) or receives it inside a ConfigException from the throwing constructors.
#pragma once

#include <cmath>

#include "deltaest/status.hpp"

namespace deltaest {

/// The result of a `validate() const noexcept`: ok() when the configuration is usable, otherwise
/// status == Status::kInvalidConfig and the path section.field[index] of the first bad value.
struct ConfigError {
  Status status = Status::kOk;   ///< kInvalidConfig when something is wrong
  const char* section = "";      ///< set by composite configs: "akf", "lfdm", "controller", ...
  const char* field = "";        ///< the config's own key: "n_r", "sigma", "la"
  int index = -1;                ///< entry of a vector/per-joint field (0-based), -1 for scalars
  double value = 0;              ///< the offending value
  const char* requirement = "";  ///< what the value must be: "finite and positive", ...

  constexpr bool ok() const noexcept { return status == Status::kOk; }
};

namespace detail {

/// The error for `field` (entry `index`, -1 for a scalar) holding `value`.
constexpr ConfigError invalid(const char* field, double value, const char* requirement,
                              int index = -1) noexcept {
  return ConfigError{Status::kInvalidConfig, "", field, index, value, requirement};
}

/// `e` with its section set to `section` when it is an error (composite configs).
constexpr ConfigError in_section(ConfigError e, const char* section) noexcept {
  if (!e.ok()) e.section = section;
  return e;
}

/// The requirements of the checks below, as they appear in messages.
inline constexpr const char* kFinite = "finite";
inline constexpr const char* kPositive = "finite and positive";
inline constexpr const char* kNonNegative = "finite and non-negative";

template <typename Scalar>
bool is_positive(Scalar v) noexcept {
  return std::isfinite(v) && v > Scalar(0);
}
template <typename Scalar>
bool is_non_negative(Scalar v) noexcept {
  return std::isfinite(v) && v >= Scalar(0);
}

/// The first entry of the vector `v` that fails `good`, reported as `field`[i]; ok() if none.
template <typename Vector, typename Predicate>
ConfigError check_entries(const char* field, const Vector& v, Predicate good,
                          const char* requirement) noexcept {
  for (int i = 0; i < int(v.size()); ++i) {
    if (!good(v(i))) return invalid(field, double(v(i)), requirement, i);
  }
  return {};
}

/// Every entry finite and > 0 / ≥ 0 / finite.
template <typename Vector>
ConfigError check_positive(const char* field, const Vector& v) noexcept {
  return check_entries(field, v, [](auto x) { return is_positive(x); }, kPositive);
}
template <typename Vector>
ConfigError check_non_negative(const char* field, const Vector& v) noexcept {
  return check_entries(field, v, [](auto x) { return is_non_negative(x); }, kNonNegative);
}
template <typename Vector>
ConfigError check_finite(const char* field, const Vector& v) noexcept {
  return check_entries(field, v, [](auto x) { return std::isfinite(x); }, kFinite);
}

/// A positive scalar (a sample time, an inertia, a filter pole).
template <typename Scalar>
ConfigError check_positive_scalar(const char* field, Scalar v) noexcept {
  return is_positive(v) ? ConfigError{} : invalid(field, double(v), kPositive);
}

/// The plant facts an estimator takes beside its tuning: the nominal inertia Ī [kg·m²] and the
/// sample time T [s], both finite and positive (reported as the fields "inertia" and "dt").
template <typename Scalar>
ConfigError check_plant_facts(Scalar inertia, Scalar dt) noexcept;

/// The first error among `errors`, ok() if there is none.
template <typename... Errors>
ConfigError first_error(const Errors&... errors) noexcept {
  ConfigError out;
  ((out.ok() ? void(out = errors) : void()), ...);
  return out;
}

template <typename Scalar>
ConfigError check_plant_facts(Scalar inertia, Scalar dt) noexcept {
  return first_error(check_positive_scalar("inertia", inertia), check_positive_scalar("dt", dt));
}

}  // namespace detail

}  // namespace deltaest
