// akf.hpp — the adaptive Kalman filter (AKF) of paper eqs. (8)–(25) on the extended state
// x = [θ; θ̇; ζ] (eq. 6), written to exploit the sparsity of A_d and H.
//
// Invariant: the configuration passed validation at construction and P stays symmetric (it is
// symmetrised after every update). After construction every member function is noexcept,
// allocation-free and bounded in time, and a call that returns anything but Status::kOk leaves
// the whole filter state (x, P, Q, R, ē, ω̄) bit-for-bit as it was.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

/// Tuning and initial values of the AKF. Defaults: paper Table 4, T = 1 ms, Ī of Table 2.
/// Layouts follow the state x = [θ1..3, θ̇1..3, ζ1..3] and the measurement z = [θ1..3, θ̇1..3].
template <typename Scalar>
struct AkfConfig {
  Scalar dt = Scalar(1e-3);  ///< sampling time T [s]
  /// Nominal inertia Ī of eq. (2) [kg·m²]; default 4.0258e-3, the Table 2 robot.
  Scalar inertia = DeltaRobot<Scalar>().nominal_inertia();
  /// diag R(0): measurement noise variances [rad², rad², rad², (rad/s)², (rad/s)², (rad/s)²].
  MeasVec<Scalar> r0 = MeasVec<Scalar>::Constant(Scalar(0.1));
  /// diag Q(0): process noise variances [rad² ×3, (rad/s)² ×3, (N·m)² ×3].
  StateVec<Scalar> q0 = StateVec<Scalar>::Constant(Scalar(1e-3));
  /// diag P(0): initial estimation error variances, same units as q0.
  StateVec<Scalar> p0 = StateVec<Scalar>::Constant(Scalar(100));
  StateVec<Scalar> x0 = StateVec<Scalar>::Zero();          ///< x̂(0) = [θ̂; θ̂̇; ζ̂](0)
  MeasVec<Scalar> e_bar0 = MeasVec<Scalar>::Zero();        ///< ē(0), mean innovation (eq. 13)
  StateVec<Scalar> omega_bar0 = StateVec<Scalar>::Zero();  ///< ω̄(0), mean state error (eq. 20)
  Scalar n_r = Scalar(1e6);  ///< N_R, memory of the R update (eqs. 12–15), > 1
  Scalar n_q = Scalar(1e6);  ///< N_Q, memory of the Q update (eqs. 12, 20–22), > 1
  bool adaptive = true;      ///< false: Q and R stay at q0, r0 (a plain Kalman filter)

  /// Empty when the configuration is usable, otherwise a message naming the bad field.
  std::string validate() const {
    const auto bad = [](const std::string& name, Scalar v, const char* what) {
      return "AkfConfig." + name + " must be " + what + ", got " +
             std::to_string(static_cast<double>(v));
    };
    const std::pair<const char*, Scalar> positive[] = {{"dt", dt}, {"inertia", inertia}};
    for (const auto& [name, v] : positive) {
      if (!std::isfinite(v) || !(v > Scalar(0))) return bad(name, v, "finite and positive");
    }
    const std::pair<const char*, Scalar> memories[] = {{"n_r", n_r}, {"n_q", n_q}};
    for (const auto& [name, v] : memories) {
      if (!std::isfinite(v) || !(v > Scalar(1))) return bad(name, v, "finite and greater than 1");
    }
    const auto check_vec = [&](const char* name, const auto& vec, bool need_positive) {
      for (Eigen::Index i = 0; i < vec.size(); ++i) {
        const Scalar v = vec(i);
        const std::string field = std::string(name) + "[" + std::to_string(i) + "]";
        if (need_positive && (!std::isfinite(v) || !(v > Scalar(0)))) {
          return bad(field, v, "finite and positive");
        }
        if (!std::isfinite(v)) return bad(field, v, "finite");
      }
      return std::string();
    };
    for (const std::string& why :
         {check_vec("r0", r0, true), check_vec("q0", q0, true), check_vec("p0", p0, true),
          check_vec("x0", x0, false), check_vec("e_bar0", e_bar0, false),
          check_vec("omega_bar0", omega_bar0, false)}) {
      if (!why.empty()) return why;
    }
    return {};
  }
};

/// The AKF of eqs. (8)–(25), H = [I₆ 0]. Measurements z = [θ; θ̇] in [rad, rad/s], input u = τ
/// in [N·m]; the estimate is ζ̂ = x̂[6:9] in [N·m].
///
/// Each step runs eqs. 9–25 in the paper's order, but never forms A_d or H as matrices:
/// A_d = I + (off-diagonal T and −T/Ī blocks), so A_d P A_dᵀ is four block row/column updates
/// (O(n²)); H P⁻ Hᵀ and P⁻ Hᵀ are blocks of P⁻; and since eqs. 23 and 25 keep only diagonals, only
/// diag(P − A_d P A_dᵀ) and the diagonal of the ω̂ outer product are computed. The full R(k) is
/// formed only inside S = H P⁻ Hᵀ + R(k). The gain is K = P⁻Hᵀ S⁻¹ by a Cholesky solve.
/// bench/akf_naive.hpp is the plain transcription it is tested against.
template <typename Scalar>
class Akf {
 public:
  using Config = AkfConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// Throws std::invalid_argument naming the bad field when `config` fails validation.
  explicit Akf(const Config& config = Config()) : config_(config) {
    if (const std::string why = config.validate(); !why.empty()) throw std::invalid_argument(why);
    t_ = config.dt;
    b_ = config.dt / config.inertia;
    c_ = -b_;
    alpha1_ = (config.n_r - 1) / config.n_r;
    alpha2_ = (config.n_q - 1) / config.n_q;
    reset();
  }

  /// One sample: prediction (eqs. 9–10), innovation (11), R update (12–15, if adaptive), gain
  /// (16), correction (17–18), Q update (19–22, if adaptive) and |diag| (23, 25).
  /// `z` = [θ; θ̇] measured at t_k [rad, rad/s]; `u` = τ held over [t_{k−1}, t_k] [N·m].
  /// Returns kNonFiniteInput for NaN/inf inputs, kNumericalFailure when S is not positive
  /// definite or a result is not finite; the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const MeasVec<Scalar>& z, const V3& u) noexcept;

  /// A dropped sample: prediction only (eqs. 9–10; P⁻ symmetrised). Q, R, ē and ω̄ stay as
  /// they are. Real-time safe: no allocation, no exceptions, bounded time.
  Status predict(const V3& u) noexcept;

  /// Back to the configured initial values x0, diag(p0), q0, r0, e_bar0, omega_bar0.
  void reset() noexcept {
    x_ = config_.x0;
    P_ = config_.p0.asDiagonal();
    q_ = config_.q0;
    r_ = config_.r0;
    e_bar_ = config_.e_bar0;
    omega_bar_ = config_.omega_bar0;
  }

  const StateVec<Scalar>& x() const noexcept { return x_; }  ///< x̂ = [θ̂; θ̂̇; ζ̂]
  V3 estimate() const noexcept { return x_.template tail<kJoints>(); }  ///< ζ̂ [N·m]
  const StateMat<Scalar>& P() const noexcept { return P_; }  ///< estimation error covariance
  const StateVec<Scalar>& q_diag() const noexcept { return q_; }  ///< diag Q(k) (eq. 23)
  const MeasVec<Scalar>& r_diag() const noexcept { return r_; }   ///< diag R(k) (eq. 25)
  const MeasVec<Scalar>& e_bar() const noexcept { return e_bar_; }      ///< ē(k) (eq. 13)
  const StateVec<Scalar>& omega_bar() const noexcept { return omega_bar_; }  ///< ω̄(k) (eq. 20)
  const Config& config() const noexcept { return config_; }

 private:
  /// A_d P A_dᵀ + diag(q) (eq. 10) by block row then column updates.
  void propagate_covariance(StateMat<Scalar>& Pm) const noexcept {
    constexpr int n = kJoints;
    Pm = P_;
    Pm.template middleRows<n>(0) += t_ * Pm.template middleRows<n>(n);
    Pm.template middleRows<n>(n) += c_ * Pm.template middleRows<n>(2 * n);
    Pm.template middleCols<n>(0) += t_ * Pm.template middleCols<n>(n);
    Pm.template middleCols<n>(n) += c_ * Pm.template middleCols<n>(2 * n);
    Pm.diagonal() += q_;
  }
  /// A_d x + B_d u (eq. 9).
  void propagate_state(const V3& u, StateVec<Scalar>& xm) const noexcept {
    constexpr int n = kJoints;
    xm.template segment<n>(0) = x_.template segment<n>(0) + t_ * x_.template segment<n>(n);
    xm.template segment<n>(n) =
        (x_.template segment<n>(n) + c_ * x_.template segment<n>(2 * n)) + b_ * u;
    xm.template segment<n>(2 * n) = x_.template segment<n>(2 * n);
  }

  Config config_;
  Scalar t_{}, b_{}, c_{};        // T, T/Ī, −T/Ī
  Scalar alpha1_{}, alpha2_{};    // eq. 12
  StateVec<Scalar> x_;
  StateMat<Scalar> P_;
  StateVec<Scalar> q_;
  MeasVec<Scalar> r_;
  MeasVec<Scalar> e_bar_;
  StateVec<Scalar> omega_bar_;
};

template <typename Scalar>
Status Akf<Scalar>::predict(const V3& u) noexcept {
  if (!u.allFinite()) return Status::kNonFiniteInput;
  StateVec<Scalar> xm;
  propagate_state(u, xm);
  StateMat<Scalar> Pm;
  propagate_covariance(Pm);
  const StateMat<Scalar> Ps = (Pm + Pm.transpose()) / Scalar(2);
  if (!xm.allFinite() || !Ps.allFinite()) return Status::kNumericalFailure;
  x_ = xm;
  P_ = Ps;
  return Status::kOk;
}

template <typename Scalar>
Status Akf<Scalar>::step(const MeasVec<Scalar>& z, const V3& u) noexcept {
  constexpr int n = kJoints, m = kMeasurements;
  if (!z.allFinite() || !u.allFinite()) return Status::kNonFiniteInput;
  const Scalar n_r = config_.n_r, n_q = config_.n_q;

  // Prediction, eqs. 9–10.
  StateVec<Scalar> xm;
  propagate_state(u, xm);
  StateMat<Scalar> Pm;
  propagate_covariance(Pm);

  // Innovation and R update, eqs. 11–15. H P⁻ Hᵀ is the top-left m×m block of P⁻.
  const MeasVec<Scalar> e = z - xm.template head<m>();
  MeasVec<Scalar> e_bar = e_bar_;
  MeasMat<Scalar> R;
  if (config_.adaptive) {
    e_bar = alpha1_ * e_bar_ + e / n_r;
    const MeasVec<Scalar> d = e - e_bar;
    R.noalias() = (d * d.transpose()) / (n_r - 1);
    R.diagonal() += alpha1_ * r_;
    R -= Pm.template topLeftCorner<m, m>() / n_r;
  } else {
    R = r_.asDiagonal();
  }

  // Gain, eq. 16: K = P⁻Hᵀ S⁻¹, i.e. S Kᵀ = H P⁻ᵀ, with P⁻Hᵀ the left m columns of P⁻.
  const MeasMat<Scalar> S = Pm.template topLeftCorner<m, m>() + R;
  const Eigen::LLT<MeasMat<Scalar>> llt(S);
  if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
  const Eigen::Matrix<Scalar, m, kStates> Kt = llt.solve(Pm.template leftCols<m>().transpose());

  // Correction, eqs. 17–18: P = P⁻ − K (H P⁻), H P⁻ the top m rows of P⁻; then symmetrised.
  const StateVec<Scalar> x_new = xm + Kt.transpose() * e;
  const StateMat<Scalar> Pu = Pm - Kt.transpose().lazyProduct(Pm.template topRows<m>());
  const StateMat<Scalar> P_new = (Pu + Pu.transpose()) / Scalar(2);

  // Q update, eqs. 19–23, diagonal only. With A_d = I + E:
  // diag(P − A P Aᵀ) = −T(2 P_θθ̇ + T P_θ̇θ̇) for θ, −c(2 P_θ̇ζ + c P_ζζ) for θ̇ (c = −T/Ī), 0 for ζ.
  StateVec<Scalar> q_new = q_;
  StateVec<Scalar> omega_bar = omega_bar_;
  MeasVec<Scalar> r_new = r_;
  if (config_.adaptive) {
    const StateVec<Scalar> w = x_new - xm;
    omega_bar = alpha2_ * omega_bar_ + w / n_q;
    const StateVec<Scalar> dw = w - omega_bar;
    StateVec<Scalar> dP;
    for (int j = 0; j < n; ++j) {
      dP(j) = -(t_ * (2 * P_new(j, n + j) + t_ * P_new(n + j, n + j)));
      dP(n + j) = -(c_ * (2 * P_new(n + j, 2 * n + j) + c_ * P_new(2 * n + j, 2 * n + j)));
      dP(2 * n + j) = Scalar(0);
    }
    q_new = (alpha2_ * q_ + dP / n_q + dw.cwiseProduct(dw) / (n_q - 1)).cwiseAbs();
    r_new = R.diagonal().cwiseAbs();
  }

  if (!x_new.allFinite() || !P_new.allFinite() || !q_new.allFinite() || !r_new.allFinite() ||
      !e_bar.allFinite() || !omega_bar.allFinite()) {
    return Status::kNumericalFailure;
  }
  x_ = x_new;
  P_ = P_new;
  q_ = q_new;
  r_ = r_new;
  e_bar_ = e_bar;
  omega_bar_ = omega_bar;
  return Status::kOk;
}

extern template struct AkfConfig<double>;
extern template struct AkfConfig<float>;
extern template class Akf<double>;
extern template class Akf<float>;

}  // namespace deltaest
