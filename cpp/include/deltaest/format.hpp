// format.hpp — host-only text: numbers in messages, ConfigError as a sentence, and the exception
// the throwing constructors raise. Not for real-time or firmware code: it builds std::string.
#pragma once

#include <cstdio>
#include <stdexcept>
#include <string>

#include "deltaest/config_error.hpp"

namespace deltaest {

/// `v` with six significant digits (printf's %g): "1e-09", "0.001", "-2.5", "nan", "inf".
inline std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// The path of the bad value: "section.field[index]", without the parts that are not set
/// ("n_r", "akf.n_r", "controller.k_t[2]").
inline std::string path(const ConfigError& e) {
  std::string p = *e.section ? std::string(e.section) + "." + e.field : std::string(e.field);
  if (e.index >= 0) p += "[" + std::to_string(e.index) + "]";
  return p;
}

/// "akf.n_r must be finite and greater than 1, got 1"; "" when `e` is ok.
inline std::string describe(const ConfigError& e) {
  if (e.ok()) return {};
  return path(e) + " must be " + e.requirement + ", got " + format_number(e.value);
}

/// Thrown by the constructors that validate a configuration (host code only: they exist when
/// exceptions are enabled). what() is describe(error()).
class ConfigException : public std::invalid_argument {
 public:
  explicit ConfigException(const ConfigError& error)
      : std::invalid_argument(describe(error)), error_(error) {}
  const ConfigError& error() const noexcept { return error_; }

 private:
  ConfigError error_;
};

#if defined(__cpp_exceptions)
namespace detail {

/// Throws ConfigException(e) unless e is ok (the throwing constructors' one line).
inline void require(const ConfigError& e) {
  if (!e.ok()) throw ConfigException(e);
}

}  // namespace detail
#endif

}  // namespace deltaest
