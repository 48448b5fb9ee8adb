// trajectory.hpp — desired trajectories: analytic task-space paths p_d(t) with analytic ṗ_d, p̈_d,
// mapped to joint space by θ_d = IK(p_d), θ̇_d = J⁻¹ṗ_d, θ̈_d = J⁻¹(p̈_d − J̇θ̇_d) (eq. 32).
#pragma once

#include <cmath>

#include "deltaest/format.hpp"
#include "deltaest/model/delta_robot.hpp"

namespace deltaest {

enum class TrajectoryKind : int {
  kPaper = 0,   ///< default experiment: c + (a cos ωt, a sin ωt, h sin 2ωt), from home at rest
  kCircle = 1,  ///< c + ρ(cos ωt, sin ωt, 0)
  kAdept = 2,   ///< Adept pick-and-place cycle: 25 mm up, 305 mm across, 25 mm down, and back
};

template <typename Scalar>
struct TrajectoryConfig {
  using V3 = Vec3<Scalar>;
  TrajectoryKind kind = TrajectoryKind::kPaper;
  V3 center = V3(0, 0, Scalar(-0.42));  ///< paper, circle: centre c [m]
  Scalar radius = Scalar(0.05);         ///< paper: a; circle: ρ [m]
  Scalar height = Scalar(0.02);         ///< paper: h [m]
  Scalar period = Scalar(2.0);          ///< paper, circle: period 2π/ω [s]
  Scalar scale = Scalar(1.0);           ///< adept: scale of the 25/305/25 mm cycle
  Scalar z_low = Scalar(-0.47);         ///< adept: pick/place height [m]
  Scalar move_time = Scalar(0.6);       ///< adept: duration of one move [s]
  Scalar dwell = Scalar(0.2);           ///< adept: rest at each end [s]
  bool start_home = true;  ///< robot starts at rest at θ = 0 (home) rather than at IK(p_d(0))

  /// The defaults of each kind (those of docs/simulation.md and the NumPy reference).
  static TrajectoryConfig defaults(TrajectoryKind k) {
    TrajectoryConfig c;
    c.kind = k;
    if (k == TrajectoryKind::kCircle) {
      c.radius = Scalar(0.08);
      c.period = Scalar(1.5);
    }
    c.start_home = k == TrajectoryKind::kPaper;
    return c;
  }

  /// ok() when valid, otherwise the first bad field.
  ConfigError validate() const noexcept {
    using detail::check_positive_scalar;
    const auto finite = [](const char* name, Scalar v) {
      return std::isfinite(v) ? ConfigError{} : detail::invalid(name, double(v), detail::kFinite);
    };
    return detail::first_error(
        detail::check_finite("center", center), check_positive_scalar("period", period),
        check_positive_scalar("scale", scale), check_positive_scalar("move_time", move_time),
        detail::is_non_negative(dwell) ? ConfigError{}
                                       : detail::invalid("dwell", double(dwell), detail::kNonNegative),
        finite("radius", radius), finite("height", height), finite("z_low", z_low));
  }
};

/// A point of the desired motion, in task space and in joint space.
template <typename Scalar>
struct TrajectoryPoint {
  Vec3<Scalar> p, dp, ddp;              ///< p_d [m], ṗ_d [m/s], p̈_d [m/s²]
  Vec3<Scalar> theta, dtheta, ddtheta;  ///< θ_d [rad], θ̇_d [rad/s], θ̈_d [rad/s²]
};

template <typename Scalar>
class Trajectory {
 public:
  using Config = TrajectoryConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// Throws ConfigException when `config` fails validation.
  Trajectory(const DeltaRobot<Scalar>& robot, const Config& config)
      : robot_(robot), config_(config) {
    detail::require(config.validate());
  }

  const Config& config() const noexcept { return config_; }

  /// p_d, ṗ_d, p̈_d at time t [s]. Real-time safe.
  void task(Scalar t, V3& p, V3& dp, V3& ddp) const noexcept {
    const Config& c = config_;
    if (c.kind == TrajectoryKind::kAdept) return adept(t, p, dp, ddp);
    const Scalar w = Scalar(2 * kPi) / c.period;
    const Scalar co = std::cos(w * t), si = std::sin(w * t);
    const Scalar a = c.radius;
    const Scalar h = c.kind == TrajectoryKind::kPaper ? c.height : Scalar(0);
    const Scalar c2 = std::cos(2 * w * t), s2 = std::sin(2 * w * t);
    p = c.center + V3(a * co, a * si, h * s2);
    dp = V3(-a * w * si, a * w * co, 2 * h * w * c2);
    ddp = V3(-a * w * w * co, -a * w * w * si, -4 * h * w * w * s2);
  }

  /// The whole point at time t, through IK. Real-time safe; kUnreachable/kSingular off the
  /// workspace.
  Status evaluate(Scalar t, TrajectoryPoint<Scalar>& out) const noexcept {
    TrajectoryPoint<Scalar> q;
    task(t, q.p, q.dp, q.ddp);
    if (const Status s = robot_.ik(q.p, q.theta); s != Status::kOk) return s;
    KinematicsData<Scalar> k;
    if (const Status s = robot_.kinematics(q.theta, V3::Zero(), k); s != Status::kOk) return s;
    const Eigen::PartialPivLU<Mat3<Scalar>> lu(k.J);
    q.dtheta = lu.solve(q.dp);
    if (const Status s = robot_.kinematics(q.theta, q.dtheta, k); s != Status::kOk) return s;
    q.ddtheta = lu.solve(q.ddp - k.Jdot * q.dtheta);
    out = q;
    return Status::kOk;
  }

  /// θ(0) of the robot at rest: home (θ = 0) or IK(p_d(0)).
  Status initial_theta(V3& theta) const noexcept {
    if (config_.start_home) {
      theta.setZero();
      return Status::kOk;
    }
    V3 p, dp, ddp;
    task(Scalar(0), p, dp, ddp);
    return robot_.ik(p, theta);
  }

 private:
  /// q(s) = 10s³ − 15s⁴ + 6s⁵ and its first two derivatives.
  static void quintic(Scalar s, Scalar& q, Scalar& dq, Scalar& ddq) noexcept {
    const Scalar s2 = s * s, s3 = s2 * s;
    q = 10 * s3 - 15 * s3 * s + 6 * s3 * s2;
    dq = 30 * s2 - 60 * s3 + 30 * s3 * s;
    ddq = 60 * s - 180 * s2 + 120 * s3;
  }

  void move(Scalar tau, Scalar x_from, Scalar x_to, V3& p, V3& dp, V3& ddp) const noexcept {
    const Scalar tm = config_.move_time, s = tau / tm, lift = Scalar(0.025) * config_.scale;
    Scalar q, dq, ddq, q1 = 1, dq1 = 0, ddq1 = 0, q2 = 0, dq2 = 0, ddq2 = 0;
    quintic(s, q, dq, ddq);
    if (s < Scalar(0.3)) quintic(s / Scalar(0.3), q1, dq1, ddq1);  // lift over the first 30 %
    if (s > Scalar(0.7)) quintic((s - Scalar(0.7)) / Scalar(0.3), q2, dq2, ddq2);  // lower
    const Scalar d = x_to - x_from, tz = Scalar(0.3) * tm;
    p = V3(x_from + d * q, 0, config_.z_low + lift * (q1 - q2));
    dp = V3(d * dq / tm, 0, lift * (dq1 - dq2) / tz);
    ddp = V3(d * ddq / (tm * tm), 0, lift * (ddq1 - ddq2) / (tz * tz));
  }

  void adept(Scalar t, V3& p, V3& dp, V3& ddp) const noexcept {
    const Scalar tm = config_.move_time, dw = config_.dwell;
    const Scalar xb = Scalar(0.1525) * config_.scale, xa = -xb;
    const Scalar period = 2 * (tm + dw);
    Scalar tc = std::fmod(t, period);
    if (tc < 0) tc += period;
    if (tc < tm) return move(tc, xa, xb, p, dp, ddp);
    if (tc >= tm + dw && tc < 2 * tm + dw) return move(tc - tm - dw, xb, xa, p, dp, ddp);
    p = V3(tc < tm + dw ? xb : xa, 0, config_.z_low);
    dp.setZero();
    ddp.setZero();
  }

  DeltaRobot<Scalar> robot_;
  Config config_;
};

}  // namespace deltaest
