// status.hpp — the result code every real-time deltaest function returns.
#pragma once

namespace deltaest {

/// Outcome of a step, a model evaluation or a configure() call. Functions that return anything
/// but kOk leave their outputs and the object's state exactly as they were before the call.
enum class Status : int {
  kOk = 0,
  kNonFiniteInput,      ///< an input holds NaN or ±inf
  kUnreachable,         ///< pose outside the workspace, or chains that cannot be assembled
  kSingular,            ///< singular configuration (parallel or serial), see docs/conventions.md
  kNumericalFailure,    ///< a factorisation failed or a result was not finite
  kInvalidConfig,       ///< a configuration value is invalid (see ConfigError for which)
  kInvalidInput,        ///< an input is outside its domain (a mass matrix that is not symmetric)
};

/// A short, human-readable description of `status` (static storage, never null).
constexpr const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kNonFiniteInput: return "input is not finite (NaN or inf)";
    case Status::kUnreachable: return "pose is out of reach (the chains cannot be assembled)";
    case Status::kSingular: return "configuration is singular";
    case Status::kNumericalFailure: return "numerical failure (factorisation failed or result not finite)";
    case Status::kInvalidConfig: return "configuration value is invalid";
    case Status::kInvalidInput: return "input is outside its domain (e.g. a mass matrix that is not symmetric)";
  }
  return "unknown status";
}

}  // namespace deltaest
