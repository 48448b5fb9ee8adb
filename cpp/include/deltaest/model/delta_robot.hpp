// delta_robot.hpp — the constant Delta robot model: closed-form kinematics, the Jacobian and its
// time derivative, and the rigid-body dynamics of paper eq. (1). Conventions: docs/conventions.md.
//
// Invariant: the parameters passed validation (constructor or configure()). Every member function
// but configure() is const, noexcept, allocation-free and bounded in time, and leaves its outputs
// untouched unless it returns Status::kOk.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

#include "deltaest/model/friction.hpp"
#include "deltaest/model/params.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

/// Kinematic quantities at (θ, θ̇), computed together from one forward-kinematics solve.
template <typename Scalar>
struct KinematicsData {
  Vec3<Scalar> p;     ///< platform position [m], base frame
  Mat3<Scalar> J;     ///< ṗ = J θ̇ [m/rad]
  Mat3<Scalar> Jdot;  ///< time derivative of J at (θ, θ̇) [m/(rad·s)]
};

template <typename Scalar>
class DeltaRobot {
 public:
  using Params = DeltaParams<Scalar>;
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;

  /// The robot of paper Table 2.
  DeltaRobot() noexcept { assign(Params()); }

#if defined(__cpp_exceptions)
  /// Throws ConfigException naming the bad field when `params` fail validation (host code;
  /// firmware uses configure()).
  explicit DeltaRobot(const Params& params) {
    detail::require(params.validate());
    assign(params);
  }
#endif

  /// Rebuilds the model from `params`: kInvalidConfig (model unchanged) when they fail
  /// validation (params.validate() says which field).
  Status configure(const Params& params) noexcept {
    if (const ConfigError e = params.validate(); !e.ok()) return e.status;
    assign(params);
    return Status::kOk;
  }

  const Params& params() const noexcept { return params_; }
  /// Ī = k_G² I_m + La²(m_a/3 + m_e + 2m_b/3), the constant nominal inertia of eq. (2) [kg·m²].
  Scalar nominal_inertia() const noexcept { return nominal_inertia_; }
  /// m_p + m_b, the mass moving with the platform [kg].
  Scalar platform_mass() const noexcept { return platform_mass_; }
  /// γ m g, the arm-gravity torque amplitude of G(θ) [N·m].
  Scalar arm_gravity() const noexcept { return arm_gravity_; }
  /// Unit vector u_i of chain i (0-based) in the base frame.
  const V3& chain_axis(int i) const noexcept { return u_[i]; }

  // ---- kinematics -------------------------------------------------------------------------

  /// Closed-form inverse kinematics, elbow-outward branch. p [m] → θ [rad].
  Status ik(const V3& p, V3& theta) const noexcept;
  /// Closed-form forward kinematics by sphere intersection, lower solution. θ [rad] → p [m].
  Status fk(const V3& theta, V3& p) const noexcept;
  /// Jacobian J with ṗ = J θ̇.
  Status jacobian(const V3& theta, M3& J) const noexcept;
  /// Closed-form time derivative J̇(θ, θ̇).
  Status jacobian_dot(const V3& theta, const V3& dtheta, M3& Jdot) const noexcept;
  /// p, J and J̇ from one forward-kinematics solve.
  Status kinematics(const V3& theta, const V3& dtheta, KinematicsData<Scalar>& out) const noexcept;

  // ---- dynamics (eq. 1) -------------------------------------------------------------------

  /// Inertia matrix M(θ) = (m_p + m_b) JᵀJ + Ī I₃ [kg·m²].
  Status mass_matrix(const V3& theta, M3& M) const noexcept;
  /// Coriolis/centrifugal matrix C(θ, θ̇) = (m_p + m_b) Jᵀ J̇; the torque is C θ̇ [N·m].
  Status coriolis(const V3& theta, const V3& dtheta, M3& C) const noexcept;
  /// Gravity torque G(θ) = −Jᵀ(m_p + m_b)(0, 0, −g) − γ m g cos θ [N·m].
  Status gravity(const V3& theta, V3& G) const noexcept;
  /// M(θ), C(θ, θ̇) θ̇ and G(θ) of eq. (1) from the kinematics `k` = kinematics(θ, θ̇): no
  /// solve, no failure (what forward_dynamics and the model-based observers share).
  void rigid_body_terms(const V3& theta, const V3& dtheta, const KinematicsData<Scalar>& k, M3& M,
                        V3& c_dtheta, V3& G) const noexcept {
    M = platform_mass_ * k.J.transpose() * k.J + nominal_inertia_ * M3::Identity();
    c_dtheta = platform_mass_ * (k.J.transpose() * (k.Jdot * dtheta));
    G = platform_mass_ * params_.g * k.J.row(2).transpose() -
        arm_gravity_ * theta.array().cos().matrix();
  }
  /// Friction-free forward dynamics θ̈ = M⁻¹(τ − C θ̇ − G) [rad/s²].
  Status forward_dynamics(const V3& theta, const V3& dtheta, const V3& tau,
                          V3& ddtheta) const noexcept;
  /// Forward dynamics with joint friction: θ̈ = M⁻¹(τ − C θ̇ − G − τ_F(θ̇)).
  Status forward_dynamics(const V3& theta, const V3& dtheta, const V3& tau,
                          const Friction<Scalar>& friction, V3& ddtheta) const noexcept;
  /// Same, also returning the kinematics at (θ, θ̇) (used by the plant and the sensors).
  Status forward_dynamics(const V3& theta, const V3& dtheta, const V3& tau,
                          const Friction<Scalar>* friction, V3& ddtheta,
                          KinematicsData<Scalar>& kin) const noexcept;

 private:
  /// Stores validated `params` and the constants derived from them.
  void assign(const Params& params) noexcept {
    params_ = params;
    for (int i = 0; i < kJoints; ++i) {
      const Scalar phi = Scalar(2.0 * kPi / 3.0) * Scalar(i);
      u_[i] = V3(std::cos(phi), std::sin(phi), Scalar(0));
      v_[i] = V3(-std::sin(phi), std::cos(phi), Scalar(0));
    }
    const Params& q = params_;
    nominal_inertia_ = q.kg * q.kg * q.im + q.la * q.la * (q.ma / 3 + q.me + 2 * q.mb / 3);
    platform_mass_ = q.mp + q.mb;
    const Scalar m = q.ma + q.me + 2 * q.mb / 3;
    const Scalar gamma = q.la * (q.ma / 2 + q.me + 2 * q.mb / 3) / m;
    arm_gravity_ = gamma * m * q.g;
  }

  /// Sphere centre c_i(θ_i) = (R + La cos θ_i) u_i − La sin θ_i e_z and its first two
  /// θ-derivatives c_i' and c_i'', from one sine/cosine evaluation per joint.
  struct Centres {
    V3 c[kJoints], d1[kJoints], d2[kJoints];
  };
  void centres(const V3& theta, Centres& out) const noexcept {
    const Scalar R = params_.f - params_.r, la = params_.la;
    for (int i = 0; i < kJoints; ++i) {
      const Scalar co = std::cos(theta(i)), si = std::sin(theta(i));
      out.c[i] = (R + la * co) * u_[i] - la * si * V3::UnitZ();
      out.d1[i] = la * (-si * u_[i] - co * V3::UnitZ());
      out.d2[i] = la * (-co * u_[i] + si * V3::UnitZ());
    }
  }
  /// Sphere intersection of the forward kinematics from precomputed centres.
  Status fk_from_centres(const Centres& k, V3& p) const noexcept;
  /// Builds the constraint Jacobians A (rows a_iᵀ), B = diag(b_i) and A⁻¹ at (θ, p); reports
  /// parallel and serial singularities.
  Status constraint_jacobians(const Centres& k, const V3& p, M3& A, V3& b,
                              M3& A_inv) const noexcept;

  Params params_;
  V3 u_[kJoints];
  V3 v_[kJoints];
  Scalar nominal_inertia_;
  Scalar platform_mass_;
  Scalar arm_gravity_;
};

// ============================================================================================
// Kinematics
// ============================================================================================

template <typename Scalar>
Status DeltaRobot<Scalar>::ik(const V3& p, V3& theta) const noexcept {
  if (!p.allFinite()) return Status::kNonFiniteInput;
  if (!(p.z() < Scalar(0))) return Status::kUnreachable;  // working branch: platform below base
  const Scalar R = params_.f - params_.r;
  const Scalar la = params_.la, lb = params_.lb;
  V3 out;
  for (int i = 0; i < kJoints; ++i) {
    const Scalar x = p.dot(u_[i]), y = p.dot(v_[i]), z = p.z();
    const Scalar A = 2 * la * (R - x);
    const Scalar B = 2 * la * z;
    const Scalar C = lb * lb - la * la - (R - x) * (R - x) - y * y - z * z;
    const Scalar rho = std::hypot(A, B);
    if (!(std::abs(C) <= rho)) return Status::kUnreachable;
    out(i) = std::atan2(B, A) + std::acos(C / rho);
  }
  theta = out;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::fk(const V3& theta, V3& p) const noexcept {
  if (!theta.allFinite()) return Status::kNonFiniteInput;
  Centres k;
  centres(theta, k);
  return fk_from_centres(k, p);
}

template <typename Scalar>
Status DeltaRobot<Scalar>::fk_from_centres(const Centres& k, V3& p) const noexcept {
  const V3 &c1 = k.c[0], &c2 = k.c[1], &c3 = k.c[2];
  const V3 d2 = c2 - c1, d3 = c3 - c1;
  const V3 n = d2.cross(d3);
  const Scalar nn = n.squaredNorm();
  // |n| is an area: compare it with La², so nearly coincident centres count as singular too.
  if (!(n.norm() > Tolerance<Scalar>::kSingular * params_.la * params_.la)) return Status::kSingular;
  // Points on the line p0 + t n satisfy 2 d_j·p = |c_j|² − |c_1|² (j = 2, 3).
  const Scalar h2 = (c2.squaredNorm() - c1.squaredNorm()) / 2;
  const Scalar h3 = (c3.squaredNorm() - c1.squaredNorm()) / 2;
  const V3 p0 = (h2 * d3.cross(n) - h3 * d2.cross(n)) / nn;
  const V3 w = p0 - c1;
  const Scalar half_b = w.dot(n);
  const Scalar disc = half_b * half_b - nn * (w.squaredNorm() - params_.lb * params_.lb);
  if (!(disc >= Scalar(0))) return Status::kUnreachable;
  const Scalar root = std::sqrt(disc);
  // The lower of the two intersections (smaller p_z) is the working branch.
  const Scalar t = (n.z() > Scalar(0) ? -half_b - root : -half_b + root) / nn;
  const V3 out = p0 + t * n;
  if (!out.allFinite()) return Status::kNumericalFailure;
  if (!(out.z() < Scalar(0))) return Status::kUnreachable;  // working branch: platform below base
  p = out;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::constraint_jacobians(const Centres& k, const V3& p, M3& A, V3& b,
                                                M3& A_inv) const noexcept {
  const Scalar eps = Tolerance<Scalar>::kSingular;
  Scalar row_norms = Scalar(1);
  for (int i = 0; i < kJoints; ++i) {
    const V3 a = p - k.c[i];
    A.row(i) = a.transpose();
    b(i) = a.dot(k.d1[i]);
    const Scalar an = a.norm();
    if (!(std::abs(b(i)) > Tolerance<Scalar>::kSerialSingular * an * params_.la)) {
      return Status::kSingular;  // serial: arm and forearm aligned
    }
    row_norms *= an;
  }
  // A⁻¹ = [a₂×a₃, a₃×a₁, a₁×a₂]/det A (columns). Every row has length Lb, so once the parallel
  // singularity test has passed this closed form is as accurate as a pivoted LU, at a third of
  // the cost.
  const V3 a1 = A.row(0).transpose(), a2 = A.row(1).transpose(), a3 = A.row(2).transpose();
  M3 cof;
  cof.col(0) = a2.cross(a3);
  cof.col(1) = a3.cross(a1);
  cof.col(2) = a1.cross(a2);
  const Scalar det = a1.dot(cof.col(0));
  if (!(std::abs(det) > eps * row_norms)) return Status::kSingular;  // parallel
  A_inv = cof / det;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::kinematics(const V3& theta, const V3& dtheta,
                                      KinematicsData<Scalar>& out) const noexcept {
  if (!theta.allFinite() || !dtheta.allFinite()) return Status::kNonFiniteInput;
  Centres c;
  centres(theta, c);
  V3 p;
  if (const Status s = fk_from_centres(c, p); s != Status::kOk) return s;
  M3 A, A_inv;
  V3 b;
  if (const Status s = constraint_jacobians(c, p, A, b, A_inv); s != Status::kOk) return s;
  const M3 J = A_inv * b.asDiagonal();
  const V3 dp = J * dtheta;
  M3 Adot;
  V3 bdot;
  for (int i = 0; i < kJoints; ++i) {
    const V3 da = dp - c.d1[i] * dtheta(i);
    Adot.row(i) = da.transpose();
    bdot(i) = da.dot(c.d1[i]) + A.row(i).dot(c.d2[i]) * dtheta(i);
  }
  const M3 Jdot = A_inv * (M3(bdot.asDiagonal()) - Adot * J);
  if (!J.allFinite() || !Jdot.allFinite()) return Status::kNumericalFailure;
  out.p = p;
  out.J = J;
  out.Jdot = Jdot;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::jacobian(const V3& theta, M3& J) const noexcept {
  KinematicsData<Scalar> k;
  if (const Status s = kinematics(theta, V3::Zero(), k); s != Status::kOk) return s;
  J = k.J;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::jacobian_dot(const V3& theta, const V3& dtheta,
                                        M3& Jdot) const noexcept {
  KinematicsData<Scalar> k;
  if (const Status s = kinematics(theta, dtheta, k); s != Status::kOk) return s;
  Jdot = k.Jdot;
  return Status::kOk;
}

// ============================================================================================
// Dynamics
// ============================================================================================

template <typename Scalar>
Status DeltaRobot<Scalar>::mass_matrix(const V3& theta, M3& M) const noexcept {
  M3 J;
  if (const Status s = jacobian(theta, J); s != Status::kOk) return s;
  M = platform_mass_ * J.transpose() * J + nominal_inertia_ * M3::Identity();
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::coriolis(const V3& theta, const V3& dtheta, M3& C) const noexcept {
  KinematicsData<Scalar> k;
  if (const Status s = kinematics(theta, dtheta, k); s != Status::kOk) return s;
  C = platform_mass_ * k.J.transpose() * k.Jdot;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::gravity(const V3& theta, V3& G) const noexcept {
  M3 J;
  if (const Status s = jacobian(theta, J); s != Status::kOk) return s;
  G = platform_mass_ * params_.g * J.row(2).transpose() -
      arm_gravity_ * theta.array().cos().matrix();
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::forward_dynamics(const V3& theta, const V3& dtheta, const V3& tau,
                                            const Friction<Scalar>* friction, V3& ddtheta,
                                            KinematicsData<Scalar>& kin) const noexcept {
  if (!tau.allFinite()) return Status::kNonFiniteInput;
  KinematicsData<Scalar> k;
  if (const Status s = kinematics(theta, dtheta, k); s != Status::kOk) return s;
  M3 M;
  V3 c_dtheta, G;
  rigid_body_terms(theta, dtheta, k, M, c_dtheta, G);
  V3 rhs = tau - c_dtheta - G;
  if (friction != nullptr) rhs -= friction->torque(dtheta);
  const Eigen::LLT<M3> llt(M);
  if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
  const V3 out = llt.solve(rhs);
  if (!out.allFinite()) return Status::kNumericalFailure;
  ddtheta = out;
  kin = k;
  return Status::kOk;
}

template <typename Scalar>
Status DeltaRobot<Scalar>::forward_dynamics(const V3& theta, const V3& dtheta, const V3& tau,
                                            V3& ddtheta) const noexcept {
  KinematicsData<Scalar> k;
  return forward_dynamics(theta, dtheta, tau, nullptr, ddtheta, k);
}

template <typename Scalar>
Status DeltaRobot<Scalar>::forward_dynamics(const V3& theta, const V3& dtheta, const V3& tau,
                                            const Friction<Scalar>& friction,
                                            V3& ddtheta) const noexcept {
  KinematicsData<Scalar> k;
  return forward_dynamics(theta, dtheta, tau, &friction, ddtheta, k);
}

extern template class DeltaRobot<double>;
extern template class DeltaRobot<float>;

}  // namespace deltaest
