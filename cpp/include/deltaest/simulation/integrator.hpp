// integrator.hpp — one-interval integrators for a second-order system θ̈ = a(θ, θ̇) with the
// input held over the interval: classical RK4 with equal substeps, and the adaptive embedded
// Dormand–Prince 5(4) pair with error control (docs/simulation.md, "Plant integration").
//
// `accel` is any callable `Status accel(const Vec& theta, const Vec& dtheta, Vec& ddtheta)`;
// a status other than kOk aborts the interval and is returned with (θ, θ̇) unchanged.
// Invariant of both: on kOk, (θ, θ̇) hold the state at the end of the interval; otherwise the
// state they held before the call.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "deltaest/config_error.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// Work done by an integrator, summed over its calls.
struct IntegratorStats {
  std::int64_t evaluations = 0;  ///< calls of `accel`
  std::int64_t accepted = 0;     ///< steps accepted
  std::int64_t rejected = 0;     ///< steps rejected by the error control (adaptive only)
};

/// `substeps` classical RK4 steps of T/substeps. Exactly 4·substeps evaluations.
/// Real-time safe: no allocation, no exceptions, bounded time.
template <typename Scalar, int N, typename Accel>
Status rk4_interval(const Accel& accel, Eigen::Matrix<Scalar, N, 1>& theta,
                    Eigen::Matrix<Scalar, N, 1>& dtheta, Scalar T, int substeps,
                    IntegratorStats& stats) noexcept {
  using V = Eigen::Matrix<Scalar, N, 1>;
  const Scalar h = T / Scalar(substeps);
  V th = theta, w = dtheta;
  for (int i = 0; i < substeps; ++i) {
    V a1, a2, a3, a4;
    stats.evaluations += 4;
    if (Status s = accel(th, w, a1); s != Status::kOk) return s;
    const V w2 = w + (h / 2) * a1;
    if (Status s = accel(th + (h / 2) * w, w2, a2); s != Status::kOk) return s;
    const V w3 = w + (h / 2) * a2;
    if (Status s = accel(th + (h / 2) * w2, w3, a3); s != Status::kOk) return s;
    const V w4 = w + h * a3;
    if (Status s = accel(th + h * w3, w4, a4); s != Status::kOk) return s;
    th = th + (h / 6) * (w + 2 * w2 + 2 * w3 + w4);
    w = w + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4);
    ++stats.accepted;
  }
  theta = th;
  dtheta = w;
  return Status::kOk;
}

/// Error control of the Dormand–Prince integrator.
template <typename Scalar>
struct DormandPrinceConfig {
  /// Local error bound ε per step: a step is accepted when every component e_i of the
  /// embedded error estimate (θ and θ̇ alike) satisfies |e_i| ≤ ε·(1 + max(|y_i|, |y_new,i|)).
  /// Default 1e-8 in double (the 10 s paper run then stays within 3e-10 rad of RK4 at twice
  /// the default resolution, docs/simulation.md), 1e-5 in float.
  Scalar tolerance = std::is_same_v<Scalar, float> ? Scalar(1e-5) : Scalar(1e-8);
  /// Step attempts (accepted and rejected) allowed per interval; more returns kNumericalFailure.
  int max_steps = 1000;

  /// ok() when valid, otherwise the bad field ("tolerance", "max_steps") and its value.
  ConfigError validate() const noexcept {
    if (!(std::isfinite(tolerance) && tolerance >= 16 * std::numeric_limits<Scalar>::epsilon() &&
          tolerance < Scalar(1))) {
      return detail::invalid("tolerance", double(tolerance),
                             "finite, at least 16 machine epsilons and below 1");
    }
    if (max_steps < 1) return detail::invalid("max_steps", double(max_steps), "at least 1");
    return {};
  }
};

/// Dormand–Prince 5(4) (the RK5(4)7M pair, FSAL) over one interval of length T with the input
/// held. Each interval starts afresh (the input, and so θ̈, jumps at the interval boundary: no
/// stage is carried across it), with the step size the controller proposed at the end of the
/// previous interval; the last step is stretched or shortened to end exactly on T.
///
/// Step-size rule (the NumPy reference implements the same rule, docs/simulation.md):
///   err = max_i |e_i| / (ε (1 + max(|y_i|, |y_new,i|))),   fac = 0.9 · err^(−1/5) clamped to
///   [0.2, 5] (to [0.2, 1] right after a rejection); accept when err ≤ 1; next h = h·fac.
/// Real-time safe: no allocation, no exceptions, at most 1 + 6·max_steps evaluations.
template <typename Scalar, int N>
class DormandPrince {
 public:
  using V = Eigen::Matrix<Scalar, N, 1>;
  using Config = DormandPrinceConfig<Scalar>;

  explicit DormandPrince(const Config& config = Config()) noexcept : config_(config) {}

  const Config& config() const noexcept { return config_; }
  /// The step the next interval starts with (≤ 0: none yet, the interval length is tried).
  Scalar proposed_step() const noexcept { return h_; }
  void reset() noexcept { h_ = Scalar(0); }

  template <typename Accel>
  Status advance(const Accel& accel, V& theta, V& dtheta, Scalar T,
                 IntegratorStats& stats) noexcept {
    // Butcher tableau of Dormand & Prince (1980); b = the 7th row (FSAL), e = b − b̂.
    constexpr Scalar a21 = Scalar(1) / 5;
    constexpr Scalar a31 = Scalar(3) / 40, a32 = Scalar(9) / 40;
    constexpr Scalar a41 = Scalar(44) / 45, a42 = Scalar(-56) / 15, a43 = Scalar(32) / 9;
    constexpr Scalar a51 = Scalar(19372) / 6561, a52 = Scalar(-25360) / 2187,
                     a53 = Scalar(64448) / 6561, a54 = Scalar(-212) / 729;
    constexpr Scalar a61 = Scalar(9017) / 3168, a62 = Scalar(-355) / 33,
                     a63 = Scalar(46732) / 5247, a64 = Scalar(49) / 176,
                     a65 = Scalar(-5103) / 18656;
    constexpr Scalar b1 = Scalar(35) / 384, b3 = Scalar(500) / 1113, b4 = Scalar(125) / 192,
                     b5 = Scalar(-2187) / 6784, b6 = Scalar(11) / 84;
    constexpr Scalar e1 = Scalar(71) / 57600, e3 = Scalar(-71) / 16695, e4 = Scalar(71) / 1920,
                     e5 = Scalar(-17253) / 339200, e6 = Scalar(22) / 525, e7 = Scalar(-1) / 40;

    const auto f = [&](const V& q, const V& dq, V& ddq) noexcept {
      ++stats.evaluations;
      return accel(q, dq, ddq);
    };
    V th = theta, w = dtheta;
    V k1;  // θ̈ at the start of the step (FSAL: the last stage of the step before)
    if (Status s = f(th, w, k1); s != Status::kOk) return s;

    Scalar h = (h_ > 0 && h_ < T) ? h_ : T;
    Scalar t = 0;
    bool rejected_last = false;
    for (int attempt = 0; attempt < config_.max_steps; ++attempt) {
      const Scalar left = T - t;
      const bool last = left <= Scalar(1.1) * h;  // stretch by up to 10 % to end on T
      const Scalar s = last ? left : h;
      // Stages: velocities W_i and accelerations K_i of y = (θ, θ̇), f(y) = (θ̇, a(θ, θ̇)).
      V k2, k3, k4, k5, k6, k7;
      const V w1 = w;
      const V w2 = w + s * (a21 * k1);
      if (Status st = f(th + s * (a21 * w1), w2, k2); st != Status::kOk) return st;
      const V w3 = w + s * (a31 * k1 + a32 * k2);
      if (Status st = f(th + s * (a31 * w1 + a32 * w2), w3, k3); st != Status::kOk) return st;
      const V w4 = w + s * (a41 * k1 + a42 * k2 + a43 * k3);
      if (Status st = f(th + s * (a41 * w1 + a42 * w2 + a43 * w3), w4, k4);
          st != Status::kOk) {
        return st;
      }
      const V w5 = w + s * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4);
      if (Status st = f(th + s * (a51 * w1 + a52 * w2 + a53 * w3 + a54 * w4), w5, k5);
          st != Status::kOk) {
        return st;
      }
      const V w6 = w + s * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5);
      if (Status st = f(th + s * (a61 * w1 + a62 * w2 + a63 * w3 + a64 * w4 + a65 * w5), w6, k6);
          st != Status::kOk) {
        return st;
      }
      const V th_new = th + s * (b1 * w1 + b3 * w3 + b4 * w4 + b5 * w5 + b6 * w6);
      const V w_new = w + s * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
      if (Status st = f(th_new, w_new, k7); st != Status::kOk) return st;
      const V w7 = w_new;
      // Embedded error estimate (5th minus 4th order solution), per component.
      const V err_th = s * (e1 * w1 + e3 * w3 + e4 * w4 + e5 * w5 + e6 * w6 + e7 * w7);
      const V err_w = s * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
      const Scalar eps = config_.tolerance;
      const Scalar err = std::max(
          (err_th.array().abs() / (eps * (1 + th.array().abs().max(th_new.array().abs()))))
              .maxCoeff(),
          (err_w.array().abs() / (eps * (1 + w.array().abs().max(w_new.array().abs()))))
              .maxCoeff());
      if (!std::isfinite(err)) return Status::kNumericalFailure;
      const Scalar grow = rejected_last ? Scalar(1) : Scalar(5);
      const Scalar fac =
          err > 0 ? std::clamp(Scalar(0.9) * std::pow(err, Scalar(-0.2)), Scalar(0.2), grow)
                  : grow;
      if (err <= 1) {
        ++stats.accepted;
        th = th_new;
        w = w_new;
        k1 = k7;
        t = last ? T : t + s;
        rejected_last = false;
        // A last step shortened to end on T keeps the step the controller had proposed.
        h = (last && s < h) ? std::max(h, s * fac) : s * fac;
        if (last) {
          h_ = std::min(h, T);
          theta = th;
          dtheta = w;
          return Status::kOk;
        }
      } else {
        ++stats.rejected;
        rejected_last = true;
        h = s * fac;
      }
    }
    return Status::kNumericalFailure;
  }

 private:
  Config config_;
  Scalar h_ = Scalar(0);
};

}  // namespace deltaest
