// akf.hpp — the adaptive Kalman filter (AKF) of paper eqs. (8)–(25) on the extended state
// x = [θ; θ̇; ζ] (eq. 6), written to exploit the sparsity of A_d and H.
//
// Invariant: the configuration passed validation at construction and P stays symmetric (it is
// symmetrised after every update). After construction every member function is noexcept,
// allocation-free and bounded in time, and a call that returns anything but Status::kOk leaves
// the whole filter state (x, P, Q, R, ē, ω̄) bit-for-bit as it was.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"

namespace deltaest {

namespace detail {

/// True when every coefficient of every argument is finite. Branch-free and vectorisable:
/// x − x is exactly 0 for finite x and NaN for ±inf or NaN, so the sum is 0 iff all are finite.
template <typename... Derived>
bool all_finite(const Eigen::DenseBase<Derived>&... m) noexcept {
  const auto probe = (... + (m.derived() - m.derived()).sum());
  return probe == decltype(probe)(0);
}

/// Cholesky factorisation S = L Lᵀ in place (lower triangle of `a` becomes L; the strict upper
/// triangle is not read), for the small fixed sizes of the filters. Returns false, with `a` then
/// unspecified, when a pivot is not positive or not finite. `inv_diag` receives 1/L_ii.
/// Real-time safe: no allocation, no exceptions, bounded time.
template <typename Scalar, int N>
bool cholesky_in_place(Eigen::Matrix<Scalar, N, N>& a,
                       Eigen::Matrix<Scalar, N, 1>& inv_diag) noexcept {
  for (int j = 0; j < N; ++j) {
    Scalar d = a(j, j);
    for (int k = 0; k < j; ++k) d -= a(j, k) * a(j, k);
    if (!(d > Scalar(0)) || !std::isfinite(d)) return false;
    const Scalar l = std::sqrt(d);
    a(j, j) = l;
    inv_diag(j) = Scalar(1) / l;
    for (int i = j + 1; i < N; ++i) {
      Scalar s = a(i, j);
      for (int k = 0; k < j; ++k) s -= a(i, k) * a(j, k);
      a(i, j) = s * inv_diag(j);
    }
  }
  return true;
}

/// Forward substitution b ← L⁻¹ b for L from cholesky_in_place.
/// Real-time safe: no allocation, no exceptions, bounded time.
template <typename Scalar, int N>
void forward_substitute(const Eigen::Matrix<Scalar, N, N>& l,
                        const Eigen::Matrix<Scalar, N, 1>& inv_diag,
                        Eigen::Matrix<Scalar, N, 1>& b) noexcept {
  for (int i = 0; i < N; ++i) {
    Scalar s = b(i);
    for (int k = 0; k < i; ++k) s -= l(i, k) * b(k);
    b(i) = s * inv_diag(i);
  }
}

/// B ← B L⁻ᵀ (the transpose of L⁻¹ Bᵀ) for L from cholesky_in_place, column by column so that
/// each update runs over a contiguous column of B.
/// Real-time safe: no allocation, no exceptions, bounded time.
template <typename Scalar, int R, int N>
void solve_right_lower_transpose(const Eigen::Matrix<Scalar, N, N>& l,
                                 const Eigen::Matrix<Scalar, N, 1>& inv_diag,
                                 Eigen::Matrix<Scalar, R, N>& b) noexcept {
  for (int i = 0; i < N; ++i) {
    for (int k = 0; k < i; ++k) b.col(i) -= l(i, k) * b.col(k);
    b.col(i) *= inv_diag(i);
  }
}

}  // namespace detail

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

namespace detail {

/// Constants of the AKF equations derived once from a validated AkfConfig. Divisions by N_R,
/// N_R − 1, N_Q, N_Q − 1 become multiplications by these reciprocals (a rounding-level change).
template <typename Scalar>
struct AkfCoefficients {
  explicit AkfCoefficients(const AkfConfig<Scalar>& c)
      : t(c.dt),
        b(c.dt / c.inertia),
        neg_b(-(c.dt / c.inertia)),
        alpha1((c.n_r - 1) / c.n_r),
        alpha2((c.n_q - 1) / c.n_q),
        inv_nr(Scalar(1) / c.n_r),
        inv_nr1(Scalar(1) / (c.n_r - 1)),
        inv_nq(Scalar(1) / c.n_q),
        inv_nq1(Scalar(1) / (c.n_q - 1)) {}
  Scalar t;                ///< T [s]
  Scalar b;                ///< T/Ī, the input entry of B_d (eq. 8)
  Scalar neg_b;            ///< −T/Ī, the ζ → θ̇ entry of A_d (eq. 8)
  Scalar alpha1, alpha2;   ///< eq. 12
  Scalar inv_nr, inv_nr1;  ///< 1/N_R, 1/(N_R − 1)
  Scalar inv_nq, inv_nq1;  ///< 1/N_Q, 1/(N_Q − 1)
};

}  // namespace detail

/// The AKF of eqs. (8)–(25), H = [I₆ 0]. Measurements z = [θ; θ̇] in [rad, rad/s], input u = τ
/// in [N·m]; the estimate is ζ̂ = x̂[6:9] in [N·m].
///
/// Each step runs eqs. 9–25 in the paper's order, but never forms A_d or H as matrices:
/// A_d = I + (off-diagonal T and −T/Ī blocks), so A_d P A_dᵀ is four block row/column updates
/// (O(n²)); H P⁻ Hᵀ and P⁻ Hᵀ are blocks of P⁻; and since eqs. 23 and 25 keep only diagonals, only
/// diag(P − A_d P A_dᵀ) and the diagonal of the ω̂ outer product are computed. The full R(k) is
/// formed only inside S = H P⁻ Hᵀ + R(k). The gain K = P⁻Hᵀ S⁻¹ of eq. 16 is applied through a
/// Cholesky factorisation S = L Lᵀ without forming K or any inverse (see step()). Results equal
/// the plain transcription bench/akf_naive.hpp to rounding (tests/cpp/test_estimators.cpp).
template <typename Scalar>
class Akf {
 public:
  using Config = AkfConfig<Scalar>;
  using V3 = Vec3<Scalar>;

  /// Throws std::invalid_argument naming the bad field when `config` fails validation.
  explicit Akf(const Config& config = Config())
      : config_(validated(config)), k_(config_) {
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
    Pm.template middleRows<n>(0) += k_.t * Pm.template middleRows<n>(n);
    Pm.template middleRows<n>(n) += k_.neg_b * Pm.template middleRows<n>(2 * n);
    Pm.template middleCols<n>(0) += k_.t * Pm.template middleCols<n>(n);
    Pm.template middleCols<n>(n) += k_.neg_b * Pm.template middleCols<n>(2 * n);
    Pm.diagonal() += q_;
  }
  /// A_d x + B_d u (eq. 9).
  void propagate_state(const V3& u, StateVec<Scalar>& xm) const noexcept {
    constexpr int n = kJoints;
    xm.template segment<n>(0) = x_.template segment<n>(0) + k_.t * x_.template segment<n>(n);
    xm.template segment<n>(n) =
        (x_.template segment<n>(n) + k_.neg_b * x_.template segment<n>(2 * n)) + k_.b * u;
    xm.template segment<n>(2 * n) = x_.template segment<n>(2 * n);
  }

  static const Config& validated(const Config& config) {
    if (const std::string why = config.validate(); !why.empty()) throw std::invalid_argument(why);
    return config;
  }

  Config config_;
  detail::AkfCoefficients<Scalar> k_;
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
  if (!detail::all_finite(xm, Ps)) return Status::kNumericalFailure;
  x_ = xm;
  P_ = Ps;
  return Status::kOk;
}

template <typename Scalar>
Status Akf<Scalar>::step(const MeasVec<Scalar>& z, const V3& u) noexcept {
  constexpr int n = kJoints, m = kMeasurements;
  if (!z.allFinite() || !u.allFinite()) return Status::kNonFiniteInput;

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
    e_bar = k_.alpha1 * e_bar_ + e * k_.inv_nr;
    const MeasVec<Scalar> d = e - e_bar;
    R.noalias() = (d * d.transpose()) * k_.inv_nr1;
    R.diagonal() += k_.alpha1 * r_;
    R -= Pm.template topLeftCorner<m, m>() * k_.inv_nr;
  } else {
    R = r_.asDiagonal();
  }

  // Gain and correction, eqs. 16–18, without forming K: with S = L Lᵀ (Cholesky) and
  // Wᵀ = P⁻Hᵀ L⁻ᵀ (P⁻Hᵀ = the left m columns of P⁻), K = Wᵀ L⁻¹, so
  //   x = x⁻ + K e = x⁻ + Wᵀ (L⁻¹ e),   P = (I − K H) P⁻ = P⁻ − Wᵀ W,
  // then symmetrised.
  MeasMat<Scalar> L = Pm.template topLeftCorner<m, m>() + R;  // S, factorised in place
  MeasVec<Scalar> inv_diag;
  if (!detail::cholesky_in_place(L, inv_diag)) return Status::kNumericalFailure;
  GainMat<Scalar> Wt = Pm.template leftCols<m>();
  detail::solve_right_lower_transpose(L, inv_diag, Wt);
  MeasVec<Scalar> v = e;
  detail::forward_substitute(L, inv_diag, v);
  const StateVec<Scalar> x_new = xm + Wt * v;
  // P = P⁻ − Wᵀ W on the lower triangle only (the product is symmetric), from the symmetrised
  // P⁻; the upper triangle is then mirrored, so P is exactly symmetric.
  const Eigen::Matrix<Scalar, m, kStates> W = Wt.transpose();  // contiguous columns
  StateMat<Scalar> P_new;
  for (int j = 0; j < kStates; ++j) {
    for (int i = j; i < kStates; ++i) {
      P_new(i, j) = (Pm(i, j) + Pm(j, i)) / Scalar(2) - W.col(i).dot(W.col(j));
    }
  }
  P_new.template triangularView<Eigen::StrictlyUpper>() = P_new.transpose();

  // Q update, eqs. 19–23, diagonal only. With c = −T/Ī, diag(P − A_d P A_dᵀ) is
  // −T(2 P_θθ̇ + T P_θ̇θ̇) for θ, −c(2 P_θ̇ζ + c P_ζζ) for θ̇ and 0 for ζ.
  StateVec<Scalar> q_new = q_;
  StateVec<Scalar> omega_bar = omega_bar_;
  MeasVec<Scalar> r_new = r_;
  if (config_.adaptive) {
    const StateVec<Scalar> w = x_new - xm;
    omega_bar = k_.alpha2 * omega_bar_ + w * k_.inv_nq;
    const StateVec<Scalar> dw = w - omega_bar;
    StateVec<Scalar> dP;
    for (int j = 0; j < n; ++j) {
      dP(j) = -(k_.t * (2 * P_new(j, n + j) + k_.t * P_new(n + j, n + j)));
      dP(n + j) = -(k_.neg_b *
                    (2 * P_new(n + j, 2 * n + j) + k_.neg_b * P_new(2 * n + j, 2 * n + j)));
      dP(2 * n + j) = Scalar(0);
    }
    q_new = (k_.alpha2 * q_ + dP * k_.inv_nq + dw.cwiseProduct(dw) * k_.inv_nq1).cwiseAbs();
    r_new = R.diagonal().cwiseAbs();
  }

  if (!detail::all_finite(x_new, P_new, q_new, r_new, e_bar, omega_bar)) {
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
