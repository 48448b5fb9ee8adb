// akf.hpp — the adaptive Kalman filter (AKF) of paper eqs. (8)–(23) and (23R) on the extended state
// x = [θ; θ̇; ζ] (eq. 6), written to exploit the sparsity of A_d and H, for N joints (3 by default).
//
// Invariant: the configuration passed validation (constructor or configure()) and P stays exactly symmetric
// (its lower triangle is computed and mirrored at every update) and positive semi-definite up to
// rounding (the R(k) that enters each correction is positive definite, by the safeguard of
// step() where eq. 14 alone would not be; in float the correction is the Joseph form, a Gram
// matrix, so that cancellation cannot make P indefinite either). After construction every member
// function is noexcept, allocation-free and bounded in time, and a call that returns anything but
// Status::kOk leaves the whole filter state (x, P, Q, R, ē, ω̄) bit-for-bit as it was.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "deltaest/config_error.hpp"
#include "deltaest/model/delta_robot.hpp"
#include "deltaest/status.hpp"
#include "deltaest/types.hpp"
#if defined(__cpp_exceptions)
#include "deltaest/format.hpp"
#endif

namespace deltaest {

namespace detail {

/// True when every coefficient of every argument is finite. One vectorisable sum: a NaN or an
/// infinity in any coefficient makes the sum NaN or infinite. (A sum that overflows although
/// every term is finite, which needs coefficients near the largest Scalar, is reported as
/// non-finite too: for a filter that is a numerical failure as well.)
template <typename... Derived>
bool all_finite(const Eigen::DenseBase<Derived>&... m) noexcept {
  return std::isfinite((... + m.derived().sum()));
}

/// Cholesky factorisation S = L Lᵀ in place (lower triangle of `a` becomes L; the strict upper
/// triangle is not read), for the small fixed sizes of the filters. `inv_diag` receives 1/L_ii,
/// computed as √d · (1/d), d = L_ii², so that the square root and the division run in parallel
/// instead of one after the other (the pivots form the longest dependency chain of the filter
/// step). With min = numeric_limits<Scalar>::min() (2.2e-308 and 4.5e307 in double, 1.2e-38 and
/// 8.5e37 in float):
/// - kSemidefinite = false: returns false, with `a` then unspecified, when a pivot d is not a
///   normal positive number of at most 1/min (NaN, infinite, ≤ 0, subnormal, or too large for
///   1/d to be normal); on that range √d and 1/d are normal and finite.
/// - kSemidefinite = true (a factor of a matrix that is positive semi-definite up to rounding):
///   a pivot d below max(min, ε·S_jj) counts as zero, so column j of L and 1/L_jj are set to
///   0 (the variance left in that direction is at the level of S's rounding, ε of Scalar), and
///   the call returns true; a NaN or infinite S still gives NaN or infinite entries of L, which
///   the caller's finiteness check sees.
/// Real-time safe: no allocation, no exceptions, bounded time.
template <bool kSemidefinite = false, typename Scalar, int N>
bool cholesky_in_place(Eigen::Matrix<Scalar, N, N>& a,
                       Eigen::Matrix<Scalar, N, 1>& inv_diag) noexcept {
  constexpr Scalar kMinPivot = std::numeric_limits<Scalar>::min();
  constexpr Scalar kMaxPivot = Scalar(1) / kMinPivot;
  constexpr Scalar kRelativeZero = std::numeric_limits<Scalar>::epsilon();
  DELTAEST_UNROLL for (int j = 0; j < N; ++j) {
    Scalar d = a(j, j);
    DELTAEST_UNROLL for (int k = 0; k < j; ++k) d -= a(j, k) * a(j, k);
    if constexpr (kSemidefinite) {
      if (d < kMinPivot || d < kRelativeZero * a(j, j)) {  // false for NaN: it propagates
        a(j, j) = Scalar(0);
        inv_diag(j) = Scalar(0);
        DELTAEST_UNROLL for (int i = j + 1; i < N; ++i) a(i, j) = Scalar(0);
        continue;
      }
    } else {
      if (!(d >= kMinPivot && d <= kMaxPivot)) return false;  // also false for NaN
    }
    const Scalar l = std::sqrt(d);
    a(j, j) = l;
    inv_diag(j) = l * (Scalar(1) / d);
    DELTAEST_UNROLL for (int i = j + 1; i < N; ++i) {
      Scalar s = a(i, j);
      DELTAEST_UNROLL for (int k = 0; k < j; ++k) s -= a(i, k) * a(j, k);
      a(i, j) = s * inv_diag(j);
    }
  }
  return true;
}

/// Column J of the lower triangle of P − Wᵀ W (kSign = −1) or P + Wᵀ W (kSign = +1), rows
/// J..N−1, as M rank-one updates of one contiguous segment (row k of the row-major `w` holds
/// W_k·; columns of `w` beyond N are not read). J is a template parameter so that the segment
/// has a compile-time length and the updates vectorise without horizontal sums.
template <int J, int kSign, typename Scalar, int M, int N, int C>
void update_lower_column(const Eigen::Matrix<Scalar, N, N>& p,
                         const Eigen::Matrix<Scalar, M, C, Eigen::RowMajor>& w,
                         Eigen::Matrix<Scalar, N, N>& out) noexcept {
  static_assert(0 <= J && J < N && C >= N, "column J of an N×N matrix; w has at least N columns");
  static_assert(kSign == 1 || kSign == -1, "an update or a downdate");
  constexpr int len = N - J;
  Eigen::Matrix<Scalar, len, 1> col = p.col(J).template tail<len>();
  DELTAEST_UNROLL for (int k = 0; k < M; ++k) {
    if constexpr (kSign < 0) {
      col -= w(k, J) * w.row(k).template segment<len>(J).transpose();
    } else {
      col += w(k, J) * w.row(k).template segment<len>(J).transpose();
    }
  }
  out.col(J).template tail<len>() = col;
}

/// The lower triangle of P − Wᵀ W (the strict upper triangle of `out` is not written).
template <typename Scalar, int M, int N, int C, int... J>
void downdate_lower(const Eigen::Matrix<Scalar, N, N>& p,
                    const Eigen::Matrix<Scalar, M, C, Eigen::RowMajor>& w,
                    Eigen::Matrix<Scalar, N, N>& out, std::integer_sequence<int, J...>) noexcept {
  (update_lower_column<J, -1>(p, w, out), ...);
}

/// The lower triangle of P + Wᵀ W (the strict upper triangle of `out` is not written).
template <typename Scalar, int M, int N, int C, int... J>
void update_lower(const Eigen::Matrix<Scalar, N, N>& p,
                  const Eigen::Matrix<Scalar, M, C, Eigen::RowMajor>& w,
                  Eigen::Matrix<Scalar, N, N>& out, std::integer_sequence<int, J...>) noexcept {
  (update_lower_column<J, 1>(p, w, out), ...);
}

/// Whether the AKFs correct P in the Joseph form (joseph_update(); positive semi-definite by
/// construction) instead of P⁻ − Wᵀ W. In float the latter loses P's small eigenvalues to
/// cancellation when R(k) ≪ H P⁻ Hᵀ and can go indefinite from sample to sample
/// (docs/realtime.md, "Found so far" (3)); in double it meets the contract, costs less, and
/// keeps the numbers of `deltaest reproduce` as they were.
template <typename Scalar>
inline constexpr bool kJosephUpdate = !std::is_same_v<Scalar, double>;

/// The Joseph form of eq. 18, P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ, for H = [I_M 0], written as
/// the Gram matrix P = G Gᵀ of G = [(I − K H) U | K L_R] (N × (N + M)), where P⁻ = U Uᵀ and
/// R = L_R L_Rᵀ are Cholesky factorisations (semi-definite: pivots at the rounding level count
/// as zero, cholesky_in_place) and K = P⁻Hᵀ S⁻¹ = Wᵀ L⁻¹. The rounding of G changes P but
/// cannot make it indefinite: the computed G Gᵀ (lower triangle, mirrored) is positive
/// semi-definite up to the rounding of that one product, about (N + M)·ε·trace P.
/// Inputs: `pm` = P⁻ (symmetric, N×N); `l`, `inv_diag` = the Cholesky factor of
/// S = H P⁻ Hᵀ + R and its inverse diagonal; `w` = W = L⁻¹ H P⁻ in the first N columns of its
/// M rows; `r` = R on its lower triangle (M×M, positive definite). Non-finite inputs give
/// non-finite entries of P (no check here). Real-time safe: no allocation, no exceptions,
/// bounded time.
template <typename Scalar, int N, int M, int C>
void joseph_update(const Eigen::Matrix<Scalar, N, N>& pm, const Eigen::Matrix<Scalar, M, M>& l,
                   const Eigen::Matrix<Scalar, M, 1>& inv_diag,
                   const Eigen::Matrix<Scalar, M, C, Eigen::RowMajor>& w,
                   const Eigen::Matrix<Scalar, M, M>& r, Eigen::Matrix<Scalar, N, N>& out) noexcept {
  static_assert(M <= N && C >= N, "H = [I_M 0] selects the first M of N states");
  // Kᵀ = L⁻ᵀ W: back substitution on whole rows of W.
  Eigen::Matrix<Scalar, M, N, Eigen::RowMajor> kt;
  DELTAEST_UNROLL for (int i = M - 1; i >= 0; --i) {
    kt.row(i) = w.row(i).template head<N>();
    DELTAEST_UNROLL for (int k = i + 1; k < M; ++k) kt.row(i) -= l(k, i) * kt.row(k);
    kt.row(i) *= inv_diag(i);
  }
  Eigen::Matrix<Scalar, N, N> u = pm;
  Eigen::Matrix<Scalar, N, 1> unused_n;
  cholesky_in_place<true>(u, unused_n);
  u.template triangularView<Eigen::StrictlyUpper>().setZero();
  Eigen::Matrix<Scalar, M, M> lr;  // L_R; the strict upper triangle of `r` is not read
  lr.template triangularView<Eigen::Lower>() = r;
  lr.template triangularView<Eigen::StrictlyUpper>().setZero();
  Eigen::Matrix<Scalar, M, 1> unused_m;
  cholesky_in_place<true>(lr, unused_m);
  // Gᵀ, row-major (N + M) × N: rows 0..N−1 are Uᵀ − (H U)ᵀ Kᵀ (H U = the top M rows of U, whose
  // columns beyond M are zero), rows N..N+M−1 are L_Rᵀ Kᵀ.
  Eigen::Matrix<Scalar, N + M, N, Eigen::RowMajor> gt;
  gt.template topRows<N>() = u.transpose();
  gt.template topRows<M>().noalias() -=
      u.template topLeftCorner<M, M>().transpose() * kt;
  gt.template bottomRows<M>().noalias() = lr.transpose() * kt;
  update_lower(Eigen::Matrix<Scalar, N, N>::Zero().eval(), gt, out,
               std::make_integer_sequence<int, N>());
  out.template triangularView<Eigen::StrictlyUpper>() = out.transpose();
}

}  // namespace detail

/// Tuning and initial values of the AKF of `N` joints (N = 3, the Delta's, by default).
/// Defaults: paper Table 4, the same value in every entry for any N. The plant facts (the sample
/// time T and the nominal inertia Ī) are not tuning: the filter takes them separately.
/// Layouts follow the state x = [θ1..N, θ̇1..N, ζ1..N] and the measurement z = [θ1..N, θ̇1..N].
template <typename Scalar, int N = kJoints>
struct AkfConfig {
  static_assert(N >= 1, "at least one joint");
  using SVec = Eigen::Matrix<Scalar, kStatesFor<N>, 1>;        ///< a state-sized vector (3N)
  using MVec = Eigen::Matrix<Scalar, kMeasurementsFor<N>, 1>;  ///< a measurement-sized one (2N)
  /// diag R(0): measurement noise variances [rad² ×N, (rad/s)² ×N].
  MVec r0 = MVec::Constant(Scalar(0.1));
  /// diag Q(0): process noise variances [rad² ×N, (rad/s)² ×N, (N·m)² ×N].
  SVec q0 = SVec::Constant(Scalar(1e-3));
  /// diag P(0): initial estimation error variances, same units as q0.
  SVec p0 = SVec::Constant(Scalar(100));
  SVec x0 = SVec::Zero();          ///< x̂(0) = [θ̂; θ̂̇; ζ̂](0)
  MVec e_bar0 = MVec::Zero();      ///< ē(0), mean innovation (eq. 13)
  SVec omega_bar0 = SVec::Zero();  ///< ω̄(0), mean state error (eq. 20)
  Scalar n_r = Scalar(1e6);  ///< N_R, memory of the R update (eqs. 12–15), > 1
  Scalar n_q = Scalar(1e6);  ///< N_Q, memory of the Q update (eqs. 12, 20–22), > 1
  bool adaptive = true;      ///< false: Q and R stay at q0, r0 (a plain Kalman filter)

  /// ok() when the configuration is usable, otherwise the first bad field.
  ConfigError validate() const noexcept {
    constexpr const char* kMemory = "finite and greater than 1";
    const auto memory = [&](const char* name, Scalar v) {
      return std::isfinite(v) && v > Scalar(1) ? ConfigError{}
                                               : detail::invalid(name, double(v), kMemory);
    };
    return detail::first_error(
        memory("n_r", n_r), memory("n_q", n_q), detail::check_positive("r0", r0),
        detail::check_positive("q0", q0), detail::check_positive("p0", p0),
        detail::check_finite("x0", x0), detail::check_finite("e_bar0", e_bar0),
        detail::check_finite("omega_bar0", omega_bar0));
  }

};

/// The running state of an AKF of `N` joints (Akf and AkfDecoupled): everything step() and
/// predict() change.
template <typename Scalar, int N = kJoints>
struct AkfState {
  using SVec = typename AkfConfig<Scalar, N>::SVec;
  using MVec = typename AkfConfig<Scalar, N>::MVec;
  SVec x;          ///< x̂ = [θ̂; θ̂̇; ζ̂]
  Eigen::Matrix<Scalar, kStatesFor<N>, kStatesFor<N>> P;  ///< error covariance (symmetric)
  SVec q;          ///< diag Q(k) (eq. 23)
  MVec r;          ///< diag R(k) (eq. 23R)
  MVec e_bar;      ///< ē(k) (eq. 13)
  SVec omega_bar;  ///< ω̄(k) (eq. 20)
};

namespace detail {

/// Constants of the AKF equations derived once from a validated AkfConfig, the per-joint Ī and
/// T. Divisions by N_R, N_R − 1, N_Q, N_Q − 1 become multiplications by these reciprocals (a
/// rounding-level change).
template <typename Scalar, int N = kJoints>
struct AkfCoefficients {
  using JVec = JointVec<Scalar, N>;
  AkfCoefficients() = default;
  AkfCoefficients(const AkfConfig<Scalar, N>& c, const JVec& inertia, Scalar dt)
      : t(dt),
        b(JVec::Constant(dt).cwiseQuotient(inertia)),
        neg_b(-b),
        alpha1((c.n_r - 1) / c.n_r),
        alpha2((c.n_q - 1) / c.n_q),
        inv_nr(Scalar(1) / c.n_r),
        inv_nr1(Scalar(1) / (c.n_r - 1)),
        inv_nq(Scalar(1) / c.n_q),
        inv_nq1(Scalar(1) / (c.n_q - 1)) {}
  Scalar t = 0;                    ///< T [s]
  JVec b = JVec::Zero();           ///< T/Ī_j, the input entries of B_d (eq. 8)
  JVec neg_b = JVec::Zero();       ///< −T/Ī_j, the ζ → θ̇ entries of A_d (eq. 8)
  Scalar alpha1 = 0, alpha2 = 0;   ///< eq. 12
  Scalar inv_nr = 0, inv_nr1 = 0;  ///< 1/N_R, 1/(N_R − 1)
  Scalar inv_nq = 0, inv_nq1 = 0;  ///< 1/N_Q, 1/(N_Q − 1)
};

}  // namespace detail

/// The AKF of eqs. (8)–(23), (23R), H = [I₂ₙ 0], for a robot of `N` joints (N = 3, the Delta's,
/// by default). Measurements z = [θ; θ̇] in [rad, rad/s] (2N), input u = τ in [N·m] (N); the
/// estimate is ζ̂ = x̂[2N:3N] in [N·m] (x̂[6:9] for the Delta).
///
/// Any number of joints: the filter needs no kinematics, only each joint's nominal inertia Ī_j
/// (eq. 2 per joint, τ_j = Ī_j θ̈_j + ζ_j), so the joint count is the last template parameter,
/// defaulting to 3: `Akf<double>`, `Akf<float>` and `Akf<S, kJosephForm>` are the Delta's filter
/// as they always were, and `AkfN<S, N>` (= `Akf<S, detail::kJosephUpdate<S>, N>`) the filter of
/// N joints. The library compiles N = 1, 3 and 6 for double and float (src/estimation.cpp); other
/// N compile from this header. A scalar Ī gives every joint the same inertia (the Delta's case);
/// a vector gives one per joint.
///
/// Each step runs eqs. 9–25 in the paper's order, but never forms A_d or H as matrices:
/// A_d = I + (off-diagonal T and −T/Ī blocks), so A_d P A_dᵀ is six 3×3 block sums on the lower
/// triangle (O(n²)); H P⁻ Hᵀ and P⁻ Hᵀ are blocks of P⁻; and since eqs. 23 and 25 keep only
/// diagonals, only diag(P − A_d P A_dᵀ) and the diagonal of the ω̂ outer product are computed.
/// The full R(k) is formed only inside S = H P⁻ Hᵀ + R(k), on its lower triangle. The gain
/// K = P⁻Hᵀ S⁻¹ of eq. 16 is applied through a Cholesky factorisation S = L Lᵀ without forming K
/// or any inverse (see step()). The corrected P of eq. 18 is, with `kJosephForm` false (the
/// default in double), P⁻ − Wᵀ W, formed as rank-one downdates of contiguous column segments,
/// and with `kJosephForm` true (the default in float, detail::kJosephUpdate) the Joseph form
/// (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ as a Gram matrix G Gᵀ (detail::joseph_update), positive
/// semi-definite by construction where P⁻ − Wᵀ W in float loses P's small eigenvalues to
/// cancellation when R(k) ≪ H P⁻ Hᵀ. The two are equal in exact arithmetic. P⁻ and P are
/// exactly symmetric (lower triangle computed, then mirrored). The small fixed-size loops are
/// unrolled (DELTAEST_UNROLL). Results equal the plain transcription bench/akf_naive.hpp (which
/// uses the same form of eq. 18) to rounding (tests/cpp/test_estimators.cpp).
template <typename Scalar, bool kJosephForm = detail::kJosephUpdate<Scalar>, int N = kJoints>
class Akf {
 public:
  static constexpr int kJointCount = N;                        ///< joints
  static constexpr int kStateCount = kStatesFor<N>;            ///< 3N states [θ; θ̇; ζ]
  static constexpr int kMeasurementCount = kMeasurementsFor<N>;  ///< 2N measurements [θ; θ̇]
  using Config = AkfConfig<Scalar, N>;
  using JVec = JointVec<Scalar, N>;  ///< a per-joint vector (N)
  using V3 = JVec;                   ///< the name of the three-joint filter's per-joint vector
  using SVec = typename Config::SVec;
  using MVec = typename Config::MVec;
  using SMat = Eigen::Matrix<Scalar, kStateCount, kStateCount>;
  using MMat = Eigen::Matrix<Scalar, kMeasurementCount, kMeasurementCount>;

  /// The paper's filter: Table 4 tuning, Ī of the Table 2 robot on every joint, T = 1 ms.
  Akf() noexcept {
    assign(Config(), JVec::Constant(DeltaRobot<Scalar>().nominal_inertia()),
           Scalar(kPaperSampleTime));
  }

#if defined(__cpp_exceptions)
  /// `config` for a robot of nominal inertia `inertia` = Ī [kg·m²] on every joint, sampled every
  /// `dt` = T [s]. Throws ConfigException naming the bad field when validate() fails (host code;
  /// firmware uses configure()).
  Akf(const Config& config, Scalar inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    assign(config, JVec::Constant(inertia), dt);
  }
  /// As above with one nominal inertia per joint, `inertia`(j) = Ī_j [kg·m²].
  Akf(const Config& config, const JVec& inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    assign(config, inertia, dt);
  }
#endif

  /// ok() when `config`, `inertia` and `dt` can build a filter, otherwise the first bad field
  /// ("inertia" and "dt" for the plant facts).
  static ConfigError validate(const Config& config, Scalar inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_plant_facts(inertia, dt));
  }
  /// As above with per-joint inertias (a bad one is reported as "inertia"[j]).
  static ConfigError validate(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    return detail::first_error(config.validate(), detail::check_positive("inertia", inertia),
                               detail::check_positive_scalar("dt", dt));
  }

  /// Rebuilds the filter (at the configured initial values, as reset()): kInvalidConfig and the
  /// filter unchanged when validate() fails.
  Status configure(const Config& config, Scalar inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    assign(config, JVec::Constant(inertia), dt);
    return Status::kOk;
  }
  /// As above with per-joint inertias.
  Status configure(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    assign(config, inertia, dt);
    return Status::kOk;
  }

  /// One sample: prediction (eqs. 9–10), innovation (11), R update (12–15, if adaptive), gain
  /// (16), correction (17–18), Q update (19–22, if adaptive) and |diag| (23, 25). Where eq. 15's
  /// R_full(k) is not positive definite (its Cholesky factorisation fails; e.g. in the first
  /// samples when N_R < P(0)/R(0)), the sample drops the −H P⁻ Hᵀ/N_R term of eq. 14 and uses
  /// α₁R(k−1) + (e − ē)(e − ē)ᵀ/(N_R − 1) instead (the Sage–Husa safeguard, a departure from
  /// the paper; counted by guarded_samples()), so that every accepted P is positive
  /// semi-definite up to rounding.
  /// `z` = [θ; θ̇] measured at t_k [rad, rad/s]; `u` = τ held over [t_{k−1}, t_k] [N·m].
  /// Returns kNonFiniteInput for NaN/inf inputs, kNumericalFailure when S is not positive
  /// definite or a result is not finite; the state is then unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const MVec& z, const JVec& u) noexcept;

  /// A dropped sample: prediction only (eqs. 9–10; P⁻ exactly symmetric). Q, R, ē and ω̄ stay as
  /// they are. Real-time safe: no allocation, no exceptions, bounded time.
  Status predict(const JVec& u) noexcept;

  /// Back to the configured initial values x0, diag(p0), q0, r0, e_bar0, omega_bar0.
  void reset() noexcept {
    x_ = config_.x0;
    P_ = config_.p0.asDiagonal();
    q_ = config_.q0;
    r_ = config_.r0;
    e_bar_ = config_.e_bar0;
    omega_bar_ = config_.omega_bar0;
    guarded_ = 0;
  }

  const SVec& x() const noexcept { return x_; }  ///< x̂ = [θ̂; θ̂̇; ζ̂]
  JVec estimate() const noexcept { return x_.template tail<N>(); }  ///< ζ̂ [N·m]
  const SMat& P() const noexcept { return P_; }  ///< estimation error covariance
  const SVec& q_diag() const noexcept { return q_; }  ///< diag Q(k) (eq. 23)
  const MVec& r_diag() const noexcept { return r_; }   ///< diag R(k) (eq. 23R)
  const MVec& e_bar() const noexcept { return e_bar_; }      ///< ē(k) (eq. 13)
  const SVec& omega_bar() const noexcept { return omega_bar_; }  ///< ω̄(k) (eq. 20)
  const Config& config() const noexcept { return config_; }
  /// Ī [kg·m²] of the first joint: the Ī of a filter built from one inertia (the Delta's).
  Scalar inertia() const noexcept { return inertia_(0); }
  const JVec& inertias() const noexcept { return inertia_; }  ///< Ī_j of every joint [kg·m²]
  Scalar dt() const noexcept { return k_.t; }            ///< T [s]
  /// The number of accepted steps since construction or reset() in which eq. 14's R(k) was not
  /// positive definite, so that the step used the safeguard's biased estimate instead (see
  /// step()). A diagnostic, not part of State: restore() leaves it as it is.
  std::int64_t guarded_samples() const noexcept { return guarded_; }

  using State = AkfState<Scalar, N>;
  /// The running state, for checkpoints and for moving a running filter to another process.
  State state() const noexcept { return {x_, P_, q_, r_, e_bar_, omega_bar_}; }
  /// Continues from `s` (from state() of a filter with the same configuration, Ī and T);
  /// kNonFiniteInput, state unchanged, unless every entry of `s` is finite.
  Status restore(const State& s) noexcept {
    if (!detail::all_finite(s.x, s.P, s.q, s.r, s.e_bar, s.omega_bar)) {
      return Status::kNonFiniteInput;
    }
    x_ = s.x;
    P_ = s.P;
    q_ = s.q;
    r_ = s.r;
    e_bar_ = s.e_bar;
    omega_bar_ = s.omega_bar;
    return Status::kOk;
  }

 private:
  void assign(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    config_ = config;
    inertia_ = inertia;
    k_ = detail::AkfCoefficients<Scalar, N>(config, inertia, dt);
    reset();
  }

  /// A_d P A_dᵀ + diag(q) (eq. 10), exactly symmetric. With A_d = I + (T blocks θ ← θ̇, D blocks
  /// θ̇ ← ζ), D = diag(c), c_j = −T/Ī_j, the N×N blocks P_ab (a, b = θ, θ̇, ζ) of the lower
  /// triangle are
  ///   (00) P00 + T P01 + T (P10 + T P11)     (10) P10 + T P11 + D (P20 + T P21)
  ///   (20) P20 + T P21                       (11) P11 + P12 D + D (P21 + P22 D)
  ///   (21) P21 + P22 D                       (22) P22
  /// and the strict upper triangle is their mirror image. (D scales rows from the left and
  /// columns from the right; with equal Ī_j every entry is rounded as with the scalar c.)
  void propagate_covariance(SMat& Pm) const noexcept {
    constexpr int n = N;
    const Scalar t = k_.t;
    const auto c = k_.neg_b.asDiagonal();
    const auto p = [this](int a, int b) { return P_.template block<n, n>(a * n, b * n); };
    Pm.template block<n, n>(0, 0) = (p(0, 0) + t * p(0, 1)) + t * (p(1, 0) + t * p(1, 1));
    Pm.template block<n, n>(n, 0) = (p(1, 0) + t * p(1, 1)) + c * (p(2, 0) + t * p(2, 1));
    Pm.template block<n, n>(2 * n, 0) = p(2, 0) + t * p(2, 1);
    Pm.template block<n, n>(n, n) = (p(1, 1) + p(1, 2) * c) + c * (p(2, 1) + p(2, 2) * c);
    Pm.template block<n, n>(2 * n, n) = p(2, 1) + p(2, 2) * c;
    Pm.template block<n, n>(2 * n, 2 * n) = p(2, 2);
    Pm.diagonal() += q_;
    Pm.template triangularView<Eigen::StrictlyUpper>() = Pm.transpose();
  }
  /// A_d x + B_d u (eq. 9).
  void propagate_state(const JVec& u, SVec& xm) const noexcept {
    constexpr int n = N;
    xm.template segment<n>(0) = x_.template segment<n>(0) + k_.t * x_.template segment<n>(n);
    xm.template segment<n>(n) =
        (x_.template segment<n>(n) + k_.neg_b.cwiseProduct(x_.template segment<n>(2 * n))) +
        k_.b.cwiseProduct(u);
    xm.template segment<n>(2 * n) = x_.template segment<n>(2 * n);
  }

  Config config_;
  JVec inertia_ = JVec::Zero();
  detail::AkfCoefficients<Scalar, N> k_;
  SVec x_;
  SMat P_;
  SVec q_;
  MVec r_;
  MVec e_bar_;
  SVec omega_bar_;
  std::int64_t guarded_ = 0;
};

/// The AKF of `N` joints with the default form of eq. 18 for `Scalar` (detail::kJosephUpdate).
template <typename Scalar, int N>
using AkfN = Akf<Scalar, detail::kJosephUpdate<Scalar>, N>;

template <typename Scalar, bool kJosephForm, int N>
Status Akf<Scalar, kJosephForm, N>::predict(const JVec& u) noexcept {
  if (!u.allFinite()) return Status::kNonFiniteInput;
  SVec xm;
  propagate_state(u, xm);
  SMat Pm;
  propagate_covariance(Pm);
  if (!detail::all_finite(xm, Pm)) return Status::kNumericalFailure;
  x_ = xm;
  P_ = Pm;
  return Status::kOk;
}

template <typename Scalar, bool kJosephForm, int N>
Status Akf<Scalar, kJosephForm, N>::step(const MVec& z, const JVec& u) noexcept {
  constexpr int n = N, m = kMeasurementCount, ns = kStateCount;
  if (!z.allFinite() || !u.allFinite()) return Status::kNonFiniteInput;

  // Prediction, eqs. 9–10.
  SVec xm;
  propagate_state(u, xm);
  SMat Pm;
  propagate_covariance(Pm);

  // Innovation and R update, eqs. 11–15, and S = H P⁻ Hᵀ + R(k) (H P⁻ Hᵀ is the top-left m×m
  // block of P⁻), all on the lower triangle: R(k) and S are symmetric by construction.
  const MVec e = z - xm.template head<m>();
  MVec e_bar = e_bar_;
  MVec r_new = r_;  // diag R(k), |·| of eq. 23R when adaptive
  MMat L;           // S on the lower triangle, then its Cholesky factor, in place
  MMat R;           // R(k) of the correction, on the lower triangle
  bool guarded = false;        // eq. 14's R(k) was not positive definite (see below)
  if (config_.adaptive) {
    e_bar = k_.alpha1 * e_bar_ + e * k_.inv_nr;
    const MVec d = e - e_bar;
    // R_full(k) of eq. 15 on the lower triangle
    DELTAEST_UNROLL for (int j = 0; j < m; ++j) {
      DELTAEST_UNROLL for (int i = j; i < m; ++i) {
        R(i, j) = d(i) * d(j) * k_.inv_nr1 - Pm(i, j) * k_.inv_nr;
      }
      R(j, j) += k_.alpha1 * r_(j);
    }
    // The Sage–Husa safeguard (docs/estimators.md, Numerics): where eq. 14's R(k) is not
    // positive definite (its Cholesky factorisation fails), this sample drops its
    // −H P⁻ Hᵀ/N_R term and uses the biased estimate α₁R(k−1) + (e − ē)(e − ē)ᵀ/(N_R − 1),
    // positive definite whenever R(k−1) is, so that P of eq. 18 stays positive semi-definite.
    MMat R_factor = R;
    MVec unused;
    guarded = !detail::cholesky_in_place(R_factor, unused);
    if (guarded) {
      DELTAEST_UNROLL for (int j = 0; j < m; ++j) {
        DELTAEST_UNROLL for (int i = j; i < m; ++i) R(i, j) = d(i) * d(j) * k_.inv_nr1;
        R(j, j) += k_.alpha1 * r_(j);
      }
    }
    DELTAEST_UNROLL for (int j = 0; j < m; ++j) {
      r_new(j) = std::abs(R(j, j));
      DELTAEST_UNROLL for (int i = j; i < m; ++i) L(i, j) = Pm(i, j) + R(i, j);
    }
  } else {
    R.setZero();
    R.diagonal() = r_;
    L = Pm.template topLeftCorner<m, m>();
    L.diagonal() += r_;
  }

  // Gain and correction, eqs. 16–18, without any inverse: with S = L Lᵀ (Cholesky, in place)
  // and W = L⁻¹ H P⁻ (H P⁻ = the top m rows of P⁻), K = Wᵀ L⁻¹, so
  //   x = x⁻ + K e = x⁻ + Wᵀ (L⁻¹ e),   P = (I − K H) P⁻ = P⁻ − Wᵀ W,
  // the latter formed on the lower triangle and mirrored, so P is exactly symmetric; or, in the
  // Joseph form, P = G Gᵀ (detail::joseph_update, which forms K from W). L⁻¹ e is solved
  // together with W, as a tenth column of the same rows.
  MVec inv_diag;
  if (!detail::cholesky_in_place(L, inv_diag)) return Status::kNumericalFailure;
  // [W | L⁻¹ e] by forward substitution on whole rows of [H P⁻ | e], each contiguous (row i of
  // H P⁻ is column i of the symmetric P⁻).
  Eigen::Matrix<Scalar, m, ns + 1, Eigen::RowMajor> Wv;
  DELTAEST_UNROLL for (int i = 0; i < m; ++i) {
    Wv.row(i).template head<ns>() = Pm.col(i).transpose();
    Wv(i, ns) = e(i);
    DELTAEST_UNROLL for (int k = 0; k < i; ++k) Wv.row(i) -= L(i, k) * Wv.row(k);
    Wv.row(i) *= inv_diag(i);
  }
  const auto W = Wv.template leftCols<ns>();
  const SVec x_new = xm + W.transpose() * Wv.col(ns);
  SMat P_new;
  if constexpr (kJosephForm) {
    // The Joseph form, positive semi-definite by construction (float: detail::kJosephUpdate).
    detail::joseph_update(Pm, L, inv_diag, Wv, R, P_new);
  } else {
    detail::downdate_lower(Pm, Wv, P_new, std::make_integer_sequence<int, ns>());
    P_new.template triangularView<Eigen::StrictlyUpper>() = P_new.transpose();
  }

  // Q update, eqs. 19–23, diagonal only. With c = −T/Ī, diag(P − A_d P A_dᵀ) is
  // −T(2 P_θθ̇ + T P_θ̇θ̇) for θ, −c(2 P_θ̇ζ + c P_ζζ) for θ̇ and 0 for ζ.
  SVec q_new = q_;
  SVec omega_bar = omega_bar_;
  if (config_.adaptive) {
    const SVec w = x_new - xm;
    omega_bar = k_.alpha2 * omega_bar_ + w * k_.inv_nq;
    const SVec dw = w - omega_bar;
    SVec dP;
    DELTAEST_UNROLL for (int j = 0; j < n; ++j) {
      dP(j) = -(k_.t * (2 * P_new(j, n + j) + k_.t * P_new(n + j, n + j)));
      dP(n + j) = -(k_.neg_b(j) *
                    (2 * P_new(n + j, 2 * n + j) + k_.neg_b(j) * P_new(2 * n + j, 2 * n + j)));
      dP(2 * n + j) = Scalar(0);
    }
    q_new = (k_.alpha2 * q_ + dP * k_.inv_nq + dw.cwiseProduct(dw) * k_.inv_nq1).cwiseAbs();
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
  guarded_ += guarded ? 1 : 0;
  return Status::kOk;
}

// Compiled once in src/estimation.cpp: N = 1, 3, 6 joints, double and float, each with the
// default form of eq. 18 for its Scalar.
extern template struct AkfConfig<double, 1>;
extern template struct AkfConfig<double, 3>;
extern template struct AkfConfig<double, 6>;
extern template struct AkfConfig<float, 1>;
extern template struct AkfConfig<float, 3>;
extern template struct AkfConfig<float, 6>;
extern template class Akf<double, detail::kJosephUpdate<double>, 1>;
extern template class Akf<double, detail::kJosephUpdate<double>, 3>;
extern template class Akf<double, detail::kJosephUpdate<double>, 6>;
extern template class Akf<float, detail::kJosephUpdate<float>, 1>;
extern template class Akf<float, detail::kJosephUpdate<float>, 3>;
extern template class Akf<float, detail::kJosephUpdate<float>, 6>;

}  // namespace deltaest
