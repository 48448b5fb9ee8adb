// friction.hpp — joint friction torque of eq. (36).
#pragma once

#include "deltaest/model/params.hpp"
#include "deltaest/status.hpp"
#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// τ_F = γ1 (tanh γ2 θ̇ − tanh γ3 θ̇) + γ4 tanh γ5 θ̇ + γ6 θ̇, per joint (eq. 36).
/// Invariant: the parameters passed validation (constructor or configure()).
template <typename Scalar>
class Friction {
 public:
  using Params = FrictionParams<Scalar>;

  /// The friction of paper Table 3.
  Friction() noexcept { assign(Params()); }

#if defined(__cpp_exceptions)
  /// Throws ConfigException naming the bad coefficient when `params` fail validation.
  explicit Friction(const Params& params) {
    detail::require(params.validate());
    assign(params);
  }
#endif

  /// kInvalidConfig (friction unchanged) when `params` fail validation.
  Status configure(const Params& params) noexcept {
    if (const ConfigError e = params.validate(); !e.ok()) return e.status;
    assign(params);
    return Status::kOk;
  }

  const Params& params() const noexcept { return params_; }

  /// Friction torque [N·m] at joint velocity `dtheta` [rad/s]. Real-time safe.
  Vec3<Scalar> torque(const Vec3<Scalar>& dtheta) const noexcept {
    const auto& p = params_;
    if (!stribeck_) {
      return (p.gamma4.array() * (p.gamma5.array() * dtheta.array()).tanh() +
              p.gamma6.array() * dtheta.array())
          .matrix();
    }
    return (p.gamma1.array() * ((p.gamma2.array() * dtheta.array()).tanh() -
                                (p.gamma3.array() * dtheta.array()).tanh()) +
            p.gamma4.array() * (p.gamma5.array() * dtheta.array()).tanh() +
            p.gamma6.array() * dtheta.array())
        .matrix();
  }

 private:
  void assign(const Params& params) noexcept {
    params_ = params;
    // With γ2 = γ3 (or γ1 = 0) the Stribeck term is exactly zero: skip its two tanh per joint.
    stribeck_ = ((params.gamma1.array() != Scalar(0)) &&
                 (params.gamma2.array() != params.gamma3.array())).any();
  }

  Params params_;
  bool stribeck_ = true;
};

}  // namespace deltaest
