// format.hpp — numbers in messages (validation errors, failure reports). Not for real-time code:
// it builds a std::string.
#pragma once

#include <cstdio>
#include <string>

namespace deltaest {

/// `v` with six significant digits (printf's %g): "1e-09", "0.001", "-2.5", "nan", "inf".
inline std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace deltaest
