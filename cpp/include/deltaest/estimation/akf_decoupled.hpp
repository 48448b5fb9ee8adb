// akf_decoupled.hpp — a fast approximation of the AKF (eqs. 8–25): three independent 3-state
// filters, one per joint, with the state [θ_j, θ̇_j, ζ_j] and the measurements [θ_j, θ̇_j].
//
// Invariant: the configuration passed validation; each per-joint covariance is symmetric; the
// full-layout views x(), P(), q_diag(), r_diag() always equal the per-joint state. A call that
// returns anything but Status::kOk leaves every joint exactly as it was.
#pragma once

#include <Eigen/Cholesky>
#include <stdexcept>
#include <string>

#include "deltaest/estimation/akf.hpp"

namespace deltaest {

/// Per-joint AKF, an approximation of deltaest::Akf with the same configuration, interface and
/// state layout ([θ1..3, θ̇1..3, ζ1..3]; P() is the full 9×9 matrix with zero cross-joint blocks).
///
/// A_d, B_d and H (eq. 8) act joint by joint, so the full filter couples the joints only through
/// its adaptive R update: the cross-joint entries of (e − ē)(e − ē)ᵀ in eq. 14 enter S (eq. 16),
/// hence K, and from there P and all later steps. This filter drops them and keeps, per joint,
/// the 2×2 R_j (θ_j and θ̇_j, including their cross term) inside the step. The cross-joint
/// entries of the ω̂ outer product (eq. 21) are dropped too, but eq. 23 discards them in the full
/// filter as well. With `adaptive = false` the two filters are mathematically identical; with
/// adaptation they differ by a small amount that tests/cpp/test_estimators.cpp quantifies.
template <typename Scalar>
class AkfDecoupled {
 public:
  using Config = AkfConfig<Scalar>;
  using V3 = Vec3<Scalar>;
  using V2 = Eigen::Matrix<Scalar, 2, 1>;
  using M2 = Eigen::Matrix<Scalar, 2, 2>;

  /// Throws std::invalid_argument naming the bad field when `config` fails validation.
  explicit AkfDecoupled(const Config& config = Config()) : config_(config) {
    if (const std::string why = config.validate(); !why.empty()) throw std::invalid_argument(why);
    t_ = config.dt;
    b_ = config.dt / config.inertia;
    c_ = -b_;
    alpha1_ = (config.n_r - 1) / config.n_r;
    alpha2_ = (config.n_q - 1) / config.n_q;
    reset();
  }

  /// One sample of eqs. 9–25 for each joint (see Akf::step for the argument contract).
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const MeasVec<Scalar>& z, const V3& u) noexcept;

  /// A dropped sample: eqs. 9–10 only for each joint; Q, R, ē, ω̄ unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status predict(const V3& u) noexcept;

  /// Back to the configured initial values.
  void reset() noexcept;

  const StateVec<Scalar>& x() const noexcept { return x_; }
  V3 estimate() const noexcept { return x_.template tail<kJoints>(); }
  const StateMat<Scalar>& P() const noexcept { return P_; }
  const StateVec<Scalar>& q_diag() const noexcept { return q_; }
  const MeasVec<Scalar>& r_diag() const noexcept { return r_; }
  const MeasVec<Scalar>& e_bar() const noexcept { return e_bar_; }
  const StateVec<Scalar>& omega_bar() const noexcept { return omega_bar_; }
  const Config& config() const noexcept { return config_; }

 private:
  /// Filter state of one joint j: x_j = [θ_j, θ̇_j, ζ_j], measurements [θ_j, θ̇_j].
  struct Joint {
    V3 x;
    Mat3<Scalar> P;
    V3 q;
    V2 r;
    V2 e_bar;
    V3 omega_bar;
  };

  void propagate(const Joint& j, Scalar u, V3& xm, Mat3<Scalar>& Pm) const noexcept {
    xm = V3(j.x(0) + t_ * j.x(1), (j.x(1) + c_ * j.x(2)) + b_ * u, j.x(2));
    Pm = j.P;
    Pm.row(0) += t_ * Pm.row(1);
    Pm.row(1) += c_ * Pm.row(2);
    Pm.col(0) += t_ * Pm.col(1);
    Pm.col(1) += c_ * Pm.col(2);
    Pm.diagonal() += j.q;
  }
  Status step_joint(const Joint& j, Scalar z_theta, Scalar z_dtheta, Scalar u,
                    Joint& out) const noexcept;
  /// Copies the per-joint state into the full-layout views.
  void scatter() noexcept;

  Config config_;
  Scalar t_{}, b_{}, c_{};
  Scalar alpha1_{}, alpha2_{};
  Joint joints_[kJoints];
  StateVec<Scalar> x_;
  StateMat<Scalar> P_;
  StateVec<Scalar> q_;
  MeasVec<Scalar> r_;
  MeasVec<Scalar> e_bar_;
  StateVec<Scalar> omega_bar_;
};

template <typename Scalar>
void AkfDecoupled<Scalar>::reset() noexcept {
  constexpr int n = kJoints;
  for (int i = 0; i < n; ++i) {
    Joint& j = joints_[i];
    j.x = V3(config_.x0(i), config_.x0(n + i), config_.x0(2 * n + i));
    j.P = V3(config_.p0(i), config_.p0(n + i), config_.p0(2 * n + i)).asDiagonal();
    j.q = V3(config_.q0(i), config_.q0(n + i), config_.q0(2 * n + i));
    j.r = V2(config_.r0(i), config_.r0(n + i));
    j.e_bar = V2(config_.e_bar0(i), config_.e_bar0(n + i));
    j.omega_bar = V3(config_.omega_bar0(i), config_.omega_bar0(n + i),
                     config_.omega_bar0(2 * n + i));
  }
  P_.setZero();
  scatter();
}

template <typename Scalar>
void AkfDecoupled<Scalar>::scatter() noexcept {
  constexpr int n = kJoints;
  for (int i = 0; i < n; ++i) {
    const Joint& j = joints_[i];
    for (int a = 0; a < 3; ++a) {
      x_(a * n + i) = j.x(a);
      q_(a * n + i) = j.q(a);
      omega_bar_(a * n + i) = j.omega_bar(a);
      for (int b = 0; b < 3; ++b) P_(a * n + i, b * n + i) = j.P(a, b);
    }
    for (int a = 0; a < 2; ++a) {
      r_(a * n + i) = j.r(a);
      e_bar_(a * n + i) = j.e_bar(a);
    }
  }
}

template <typename Scalar>
Status AkfDecoupled<Scalar>::step_joint(const Joint& j, Scalar z_theta, Scalar z_dtheta, Scalar u,
                                        Joint& out) const noexcept {
  const Scalar n_r = config_.n_r, n_q = config_.n_q;
  V3 xm;
  Mat3<Scalar> Pm;
  propagate(j, u, xm, Pm);  // eqs. 9–10

  const V2 e(z_theta - xm(0), z_dtheta - xm(1));  // eq. 11
  V2 e_bar = j.e_bar;
  M2 R;
  if (config_.adaptive) {  // eqs. 13–15, per joint
    e_bar = alpha1_ * j.e_bar + e / n_r;
    const V2 d = e - e_bar;
    R.noalias() = (d * d.transpose()) / (n_r - 1);
    R.diagonal() += alpha1_ * j.r;
    R -= Pm.template topLeftCorner<2, 2>() / n_r;
  } else {
    R = j.r.asDiagonal();
  }

  const M2 S = Pm.template topLeftCorner<2, 2>() + R;  // eq. 16
  const Eigen::LLT<M2> llt(S);
  if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
  const Eigen::Matrix<Scalar, 2, 3> Kt = llt.solve(Pm.template leftCols<2>().transpose());

  out.x = xm + Kt.transpose() * e;  // eq. 17
  const Mat3<Scalar> Pu = Pm - Kt.transpose() * Pm.template topRows<2>();  // eq. 18
  out.P = (Pu + Pu.transpose()) / Scalar(2);
  out.e_bar = e_bar;
  out.q = j.q;
  out.r = j.r;
  out.omega_bar = j.omega_bar;
  if (config_.adaptive) {  // eqs. 19–23, 25, diagonals only
    const V3 w = out.x - xm;
    out.omega_bar = alpha2_ * j.omega_bar + w / n_q;
    const V3 dw = w - out.omega_bar;
    const V3 dP(-(t_ * (2 * out.P(0, 1) + t_ * out.P(1, 1))),
                -(c_ * (2 * out.P(1, 2) + c_ * out.P(2, 2))), Scalar(0));
    out.q = (alpha2_ * j.q + dP / n_q + dw.cwiseProduct(dw) / (n_q - 1)).cwiseAbs();
    out.r = R.diagonal().cwiseAbs();
  }
  if (!out.x.allFinite() || !out.P.allFinite() || !out.q.allFinite() || !out.r.allFinite() ||
      !out.e_bar.allFinite() || !out.omega_bar.allFinite()) {
    return Status::kNumericalFailure;
  }
  return Status::kOk;
}

template <typename Scalar>
Status AkfDecoupled<Scalar>::step(const MeasVec<Scalar>& z, const V3& u) noexcept {
  constexpr int n = kJoints;
  if (!z.allFinite() || !u.allFinite()) return Status::kNonFiniteInput;
  Joint next[n];
  for (int i = 0; i < n; ++i) {
    if (const Status s = step_joint(joints_[i], z(i), z(n + i), u(i), next[i]); s != Status::kOk) {
      return s;
    }
  }
  for (int i = 0; i < n; ++i) joints_[i] = next[i];
  scatter();
  return Status::kOk;
}

template <typename Scalar>
Status AkfDecoupled<Scalar>::predict(const V3& u) noexcept {
  constexpr int n = kJoints;
  if (!u.allFinite()) return Status::kNonFiniteInput;
  V3 xm[n];
  Mat3<Scalar> Pm[n];
  for (int i = 0; i < n; ++i) {
    propagate(joints_[i], u(i), xm[i], Pm[i]);
    Pm[i] = ((Pm[i] + Pm[i].transpose()) / Scalar(2)).eval();
    if (!xm[i].allFinite() || !Pm[i].allFinite()) return Status::kNumericalFailure;
  }
  for (int i = 0; i < n; ++i) {
    joints_[i].x = xm[i];
    joints_[i].P = Pm[i];
  }
  scatter();
  return Status::kOk;
}

extern template class AkfDecoupled<double>;
extern template class AkfDecoupled<float>;

}  // namespace deltaest
