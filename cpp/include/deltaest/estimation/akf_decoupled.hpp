// akf_decoupled.hpp — a fast approximation of the AKF (eqs. 8–25): N independent 3-state
// filters, one per joint (N = 3 by default), with the state [θ_j, θ̇_j, ζ_j] and the
// measurements [θ_j, θ̇_j].
//
// Invariant: the configuration passed validation; the per-joint covariances are symmetric by
// construction (only their six distinct entries are stored) and positive semi-definite up to
// rounding (each joint's R_j that enters the correction is positive definite, by the safeguard
// of Akf::step applied per joint, and in float the correction is the Joseph form, a Gram
// matrix, as in Akf); the P() view
// always equals them. A call that returns anything but Status::kOk leaves the filter exactly as
// it was.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>

#include "deltaest/estimation/akf.hpp"

namespace deltaest {

/// Per-joint AKF, an approximation of deltaest::Akf with the same configuration, interface and
/// state layout ([θ1..N, θ̇1..N, ζ1..N]; P() is the full 3N×3N matrix with zero cross-joint
/// entries, q_diag() and r_diag() as in Akf). The joint count N is the last template parameter,
/// 3 by default, as in Akf; `AkfDecoupledN<S, N>` is the filter of N joints with the default
/// form of eq. 18.
///
/// A_d, B_d and H (eq. 8) act joint by joint, so the full filter couples the joints only through
/// its adaptive R update: the cross-joint entries of (e − ē)(e − ē)ᵀ in eq. 14 enter S (eq. 16),
/// hence K, and from there P and all later steps. This filter drops them and keeps, per joint,
/// the 2×2 R_j (θ_j and θ̇_j, including their cross term) inside the step. It also drops the
/// cross-joint entries of the ω̂ outer product (eq. 21), which the full filter discards as well
/// (eq. 23 keeps only diag Q). With `adaptive = false` the two filters are mathematically
/// identical; with adaptation they differ by a small amount that tests/cpp/test_estimators.cpp
/// quantifies.
///
/// Layout: the N 3×3 per-joint covariances are stored "structure of arrays" — entry (a, b)
/// of every joint's covariance in one N-vector over the joints — so that each equation below runs
/// for all joints at once, element-wise, with the 2×2 Cholesky factorisation written out.
template <typename Scalar, bool kJosephForm = detail::kJosephUpdate<Scalar>, int N = kJoints>
class AkfDecoupled {
  using Full = Akf<Scalar, kJosephForm, N>;

 public:
  static constexpr int kJointCount = N;
  static constexpr int kStateCount = kStatesFor<N>;
  static constexpr int kMeasurementCount = kMeasurementsFor<N>;
  using Config = AkfConfig<Scalar, N>;
  using JVec = JointVec<Scalar, N>;
  using V3 = JVec;
  using SVec = typename Full::SVec;
  using MVec = typename Full::MVec;
  using SMat = typename Full::SMat;

  /// The paper's tuning (Table 4), Ī of the Table 2 robot on every joint, T = 1 ms.
  AkfDecoupled() noexcept {
    assign(Config(), JVec::Constant(DeltaRobot<Scalar>().nominal_inertia()),
           Scalar(kPaperSampleTime));
  }

#if defined(__cpp_exceptions)
  /// As Akf(config, inertia, dt): throws ConfigException naming the bad field.
  AkfDecoupled(const Config& config, Scalar inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    assign(config, JVec::Constant(inertia), dt);
  }
  /// As above with one nominal inertia per joint.
  AkfDecoupled(const Config& config, const JVec& inertia, Scalar dt) {
    detail::require(validate(config, inertia, dt));
    assign(config, inertia, dt);
  }
#endif

  /// The same checks as Akf::validate.
  static ConfigError validate(const Config& config, Scalar inertia, Scalar dt) noexcept {
    return Full::validate(config, inertia, dt);
  }
  static ConfigError validate(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    return Full::validate(config, inertia, dt);
  }

  /// Rebuilds the filter at its initial values; kInvalidConfig and the filter unchanged when
  /// validate() fails.
  Status configure(const Config& config, Scalar inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    assign(config, JVec::Constant(inertia), dt);
    return Status::kOk;
  }
  Status configure(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    if (const ConfigError e = validate(config, inertia, dt); !e.ok()) return e.status;
    assign(config, inertia, dt);
    return Status::kOk;
  }

  /// One sample of eqs. 9–25 for each joint; same contract as Akf::step.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const MVec& z, const JVec& u) noexcept;

  /// A dropped sample: eqs. 9–10 only for each joint; Q, R, ē, ω̄ unchanged.
  /// Real-time safe: no allocation, no exceptions, bounded time.
  Status predict(const JVec& u) noexcept;

  /// Back to the configured initial values.
  void reset() noexcept {
    x_ = config_.x0;
    q_ = config_.q0;
    r_ = config_.r0;
    e_bar_ = config_.e_bar0;
    omega_bar_ = config_.omega_bar0;
    Cov c;
    c.p00 = config_.p0.template segment<N>(0).array();
    c.p11 = config_.p0.template segment<N>(N).array();
    c.p22 = config_.p0.template segment<N>(2 * N).array();
    c.p01.setZero();
    c.p02.setZero();
    c.p12.setZero();
    cov_ = c;
    P_.setZero();
    scatter();
    guarded_ = 0;
  }

  const SVec& x() const noexcept { return x_; }
  JVec estimate() const noexcept { return x_.template tail<N>(); }
  const SMat& P() const noexcept { return P_; }
  const SVec& q_diag() const noexcept { return q_; }
  const MVec& r_diag() const noexcept { return r_; }
  const MVec& e_bar() const noexcept { return e_bar_; }
  const SVec& omega_bar() const noexcept { return omega_bar_; }
  const Config& config() const noexcept { return config_; }
  /// Ī [kg·m²] of the first joint: the Ī of a filter built from one inertia (the Delta's).
  Scalar inertia() const noexcept { return inertia_(0); }
  const JVec& inertias() const noexcept { return inertia_; }  ///< Ī_j of every joint [kg·m²]
  Scalar dt() const noexcept { return k_.t; }            ///< T [s]
  /// As Akf::guarded_samples(): the accepted steps since construction or reset() in which some
  /// joint's 2×2 R_j of eq. 14 was not positive definite (that joint used the biased estimate).
  std::int64_t guarded_samples() const noexcept { return guarded_; }

  using State = AkfState<Scalar, N>;
  /// The running state, as Akf::state(); P holds only the per-joint blocks' diagonals.
  State state() const noexcept { return {x_, P_, q_, r_, e_bar_, omega_bar_}; }
  /// Continues from `s` (from state() of a filter with the same configuration, Ī and T; only the
  /// per-joint entries of s.P are read); kNonFiniteInput, state unchanged, unless every entry of
  /// `s` is finite.
  Status restore(const State& s) noexcept {
    if (!detail::all_finite(s.x, s.P, s.q, s.r, s.e_bar, s.omega_bar)) {
      return Status::kNonFiniteInput;
    }
    constexpr int n = N;
    const auto entry = [&s](int a, int b) {
      return A3(s.P.template block<n, n>(a * n, b * n).diagonal().array());
    };
    cov_ = Cov{entry(0, 0), entry(0, 1), entry(0, 2), entry(1, 1), entry(1, 2), entry(2, 2)};
    x_ = s.x;
    q_ = s.q;
    r_ = s.r;
    e_bar_ = s.e_bar;
    omega_bar_ = s.omega_bar;
    P_.setZero();
    scatter();
    return Status::kOk;
  }

 private:
  using A3 = Eigen::Array<Scalar, N, 1>;  ///< one entry per joint

  /// The per-joint covariances over [θ_j, θ̇_j, ζ_j]: entry (a, b) of joint j is pab(j).
  struct Cov {
    A3 p00, p01, p02, p11, p12, p22;
  };

  void assign(const Config& config, const JVec& inertia, Scalar dt) noexcept {
    config_ = config;
    inertia_ = inertia;
    k_ = detail::AkfCoefficients<Scalar, N>(config, inertia, dt);
    reset();
  }

  /// Eqs. 9–10 for every joint: x⁻ = A_d x + B_d u, P⁻ = A_d P A_dᵀ + diag(q) with
  /// A_d = [[1, T, 0], [0, 1, c_j], [0, 0, 1]] per joint, c_j = −T/Ī_j.
  void propagate(const A3& u, A3& xm0, A3& xm1, A3& xm2, Cov& m) const noexcept {
    constexpr int n = N;
    const Scalar t = k_.t;
    const A3 c = k_.neg_b.array();
    const A3 x0 = x_.template segment<n>(0).array(), x1 = x_.template segment<n>(n).array(),
             x2 = x_.template segment<n>(2 * n).array();
    xm0 = x0 + t * x1;
    xm1 = (x1 + c * x2) + k_.b.array() * u;
    xm2 = x2;
    const Cov& p = cov_;
    m.p00 = (p.p00 + t * p.p01) + t * (p.p01 + t * p.p11) + q_.template segment<n>(0).array();
    m.p01 = (p.p01 + t * p.p11) + c * (p.p02 + t * p.p12);
    m.p02 = p.p02 + t * p.p12;
    m.p11 = (p.p11 + c * p.p12) + c * (p.p12 + c * p.p22) + q_.template segment<n>(n).array();
    m.p12 = p.p12 + c * p.p22;
    m.p22 = p.p22 + q_.template segment<n>(2 * n).array();
  }

  /// [a; b; c] as one vector (fixed-size segment writes; no comma initialiser, whose
  /// dynamic-size blocks trip GCC's -Warray-bounds for 3-float packets).
  template <int K>
  static Eigen::Matrix<Scalar, K * N, 1> stack(const A3 (&parts)[K]) noexcept {
    Eigen::Matrix<Scalar, K * N, 1> out;
    for (int i = 0; i < K; ++i) out.template segment<N>(i * N) = parts[i].matrix();
    return out;
  }

  /// √d where d is a pivot of a semi-definite Cholesky factorisation and `inv` = 1/√d, both 0
  /// where d < max(min, ε·`diag`) (`diag` the factored matrix's diagonal entry): the per-joint
  /// form of detail::cholesky_in_place<true>. NaN propagates.
  static A3 semidefinite_root(const A3& d, const A3& diag, A3& inv) noexcept {
    constexpr Scalar kMinPivot = std::numeric_limits<Scalar>::min();
    constexpr Scalar kRelativeZero = std::numeric_limits<Scalar>::epsilon();
    const auto zero = (d < kMinPivot) || (d < kRelativeZero * diag);
    const A3 l = zero.select(Scalar(0), d.sqrt());
    inv = zero.select(Scalar(0), l / d);
    return l;
  }

  /// Eq. 18 in the Joseph form for every joint, as detail::joseph_update does for the full
  /// filter: P = G Gᵀ with G = [(I − K H) U | K L_R], P⁻ = U Uᵀ and R_j = L_R L_Rᵀ
  /// (semi-definite Cholesky factors, semidefinite_root), K = Wᵀ L⁻¹ from the factor
  /// L = [[l00, 0], [l10, l11]] of S (given as l10, 1/l00, 1/l11) and the rows w0, w1 of W.
  /// Positive semi-definite by construction, up to the rounding of the final products.
  static void joseph_update(const Cov& m, const A3& l10, const A3& inv_l00, const A3& inv_l11,
                            const A3 (&w0)[3], const A3 (&w1)[3], const A3& r00, const A3& r01,
                            const A3& r11, Cov& p) noexcept {
    // Kᵀ = L⁻ᵀ W: row 1 (k1a = K(a, 1)), then row 0 (k0a = K(a, 0)).
    const A3 k10 = w1[0] * inv_l11, k11 = w1[1] * inv_l11, k12 = w1[2] * inv_l11;
    const A3 k00 = (w0[0] - l10 * k10) * inv_l00, k01 = (w0[1] - l10 * k11) * inv_l00,
             k02 = (w0[2] - l10 * k12) * inv_l00;
    // U, lower triangular, with P⁻ = U Uᵀ.
    A3 iu00, iu11, unused;
    const A3 u00 = semidefinite_root(m.p00, m.p00, iu00);
    const A3 u10 = m.p01 * iu00, u20 = m.p02 * iu00;
    const A3 u11 = semidefinite_root(m.p11 - u10 * u10, m.p11, iu11);
    const A3 u21 = (m.p12 - u20 * u10) * iu11;
    const A3 u22 = semidefinite_root(m.p22 - u20 * u20 - u21 * u21, m.p22, unused);
    // (I − K H) U, with H U = [[u00, 0, 0], [u10, u11, 0]]: rows (ga0, ga1, ga2).
    const A3 g00 = u00 - k00 * u00 - k10 * u10, g01 = -(k10 * u11);
    const A3 g10 = u10 - k01 * u00 - k11 * u10, g11 = u11 - k11 * u11;
    const A3 g20 = u20 - k02 * u00 - k12 * u10, g21 = u21 - k12 * u11, g22 = u22;
    // K L_R, L_R = [[lr00, 0], [lr10, lr11]]: rows (ha0, ha1).
    A3 ilr00;
    const A3 lr00 = semidefinite_root(r00, r00, ilr00);
    const A3 lr10 = r01 * ilr00;
    const A3 lr11 = semidefinite_root(r11 - lr10 * lr10, r11, unused);
    const A3 h00 = k00 * lr00 + k10 * lr10, h01 = k10 * lr11;
    const A3 h10 = k01 * lr00 + k11 * lr10, h11 = k11 * lr11;
    const A3 h20 = k02 * lr00 + k12 * lr10, h21 = k12 * lr11;
    p.p00 = (g00 * g00 + g01 * g01) + (h00 * h00 + h01 * h01);
    p.p01 = (g00 * g10 + g01 * g11) + (h00 * h10 + h01 * h11);
    p.p02 = (g00 * g20 + g01 * g21) + (h00 * h20 + h01 * h21);
    p.p11 = (g10 * g10 + g11 * g11) + (h10 * h10 + h11 * h11);
    p.p12 = (g10 * g20 + g11 * g21) + (h10 * h20 + h11 * h21);
    p.p22 = (g20 * g20 + g21 * g21 + g22 * g22) + (h20 * h20 + h21 * h21);
  }

  /// Writes the per-joint covariances into the full-layout P_ (cross-joint entries stay 0).
  void scatter() noexcept {
    constexpr int n = N;
    const Cov& c = cov_;
    const A3* entries[3][3] = {{&c.p00, &c.p01, &c.p02}, {&c.p01, &c.p11, &c.p12},
                               {&c.p02, &c.p12, &c.p22}};
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        P_.template block<n, n>(a * n, b * n).diagonal() = entries[a][b]->matrix();
      }
    }
  }

  Config config_;
  JVec inertia_ = JVec::Zero();
  detail::AkfCoefficients<Scalar, N> k_;
  Cov cov_;
  SVec x_;
  SMat P_;
  SVec q_;
  MVec r_;
  MVec e_bar_;
  SVec omega_bar_;
  std::int64_t guarded_ = 0;
};

/// The decoupled AKF of `N` joints with the default form of eq. 18 for `Scalar`.
template <typename Scalar, int N>
using AkfDecoupledN = AkfDecoupled<Scalar, detail::kJosephUpdate<Scalar>, N>;

template <typename Scalar, bool kJosephForm, int N>
Status AkfDecoupled<Scalar, kJosephForm, N>::step(const MVec& z, const JVec& u) noexcept {
  constexpr int n = N;
  if (!z.allFinite() || !u.allFinite()) return Status::kNonFiniteInput;

  A3 xm0, xm1, xm2;  // x⁻ = [θ, θ̇, ζ]⁻ of every joint
  Cov m;             // P⁻
  propagate(u.array(), xm0, xm1, xm2, m);

  // Innovation (eq. 11) and the 2×2 R_j (eqs. 13–15): [[r00, r01], [r01, r11]].
  const A3 e0 = z.template segment<n>(0).array() - xm0;
  const A3 e1 = z.template segment<n>(n).array() - xm1;
  A3 eb0 = e_bar_.template segment<n>(0).array(), eb1 = e_bar_.template segment<n>(n).array();
  const A3 r0 = r_.template segment<n>(0).array(), r1 = r_.template segment<n>(n).array();
  A3 r00 = r0, r01 = A3::Zero(), r11 = r1;
  bool guarded = false;  // some joint's R_j of eq. 14 was not positive definite (below)
  if (config_.adaptive) {
    eb0 = k_.alpha1 * eb0 + e0 * k_.inv_nr;
    eb1 = k_.alpha1 * eb1 + e1 * k_.inv_nr;
    const A3 d0 = e0 - eb0, d1 = e1 - eb1;
    // The biased estimate α₁R(k−1) + d dᵀ/(N_R − 1), then eq. 14's −H P⁻ Hᵀ/N_R term.
    const A3 b00 = d0 * d0 * k_.inv_nr1 + k_.alpha1 * r0, b01 = d0 * d1 * k_.inv_nr1,
             b11 = d1 * d1 * k_.inv_nr1 + k_.alpha1 * r1;
    r00 = b00 - m.p00 * k_.inv_nr;
    r01 = b01 - m.p01 * k_.inv_nr;
    r11 = b11 - m.p11 * k_.inv_nr;
    // The safeguard of Akf::step per joint: a 2×2 R_j is positive definite exactly when its
    // first pivot r00 and its determinant are positive; where not, the biased estimate.
    const auto definite = (r00 > Scalar(0)) && (r00 * r11 - r01 * r01 > Scalar(0));
    if (!definite.all()) {
      guarded = true;
      r00 = definite.select(r00, b00);
      r01 = definite.select(r01, b01);
      r11 = definite.select(r11, b11);
    }
  }

  // Eq. 16 as in Akf::step: S = L Lᵀ written out for 2×2, Wᵀ = P⁻Hᵀ L⁻ᵀ (columns w0, w1).
  const A3 s00 = m.p00 + r00, s01 = m.p01 + r01, s11 = m.p11 + r11;
  // Pivots must be positive and finite (1/√d is then finite for every such d, subnormal too).
  if (!((s00 > Scalar(0)) && s00.isFinite()).all()) return Status::kNumericalFailure;
  const A3 inv_l00 = s00.sqrt().inverse();
  const A3 l10 = s01 * inv_l00;
  const A3 pivot = s11 - l10 * l10;
  if (!((pivot > Scalar(0)) && pivot.isFinite()).all()) return Status::kNumericalFailure;
  const A3 inv_l11 = pivot.sqrt().inverse();
  const A3 w00 = m.p00 * inv_l00, w01 = m.p01 * inv_l00, w02 = m.p02 * inv_l00;
  const A3 w10 = (m.p01 - l10 * w00) * inv_l11, w11 = (m.p11 - l10 * w01) * inv_l11,
           w12 = (m.p12 - l10 * w02) * inv_l11;
  const A3 v0 = e0 * inv_l00, v1 = (e1 - l10 * v0) * inv_l11;

  // Correction, eqs. 17–18: x = x⁻ + Wᵀ L⁻¹ e, P = P⁻ − Wᵀ W, or P in the Joseph form
  // (kJosephForm, as in Akf).
  const A3 x0 = xm0 + (w00 * v0 + w10 * v1);
  const A3 x1 = xm1 + (w01 * v0 + w11 * v1);
  const A3 x2 = xm2 + (w02 * v0 + w12 * v1);
  Cov p;
  if constexpr (kJosephForm) {
    joseph_update(m, l10, inv_l00, inv_l11, {w00, w01, w02}, {w10, w11, w12}, r00, r01, r11, p);
  } else {
    p.p00 = m.p00 - (w00 * w00 + w10 * w10);
    p.p01 = m.p01 - (w00 * w01 + w10 * w11);
    p.p02 = m.p02 - (w00 * w02 + w10 * w12);
    p.p11 = m.p11 - (w01 * w01 + w11 * w11);
    p.p12 = m.p12 - (w01 * w02 + w11 * w12);
    p.p22 = m.p22 - (w02 * w02 + w12 * w12);
  }

  const SVec x_new = stack<3>({x0, x1, x2});
  const SVec xm = stack<3>({xm0, xm1, xm2});
  SVec q_new = q_, omega_bar = omega_bar_;
  MVec r_new = r_, e_bar = e_bar_;
  if (config_.adaptive) {  // eqs. 19–23, 25, diagonals only
    const Scalar t = k_.t;
    const A3 c = k_.neg_b.array();
    const SVec w = x_new - xm;
    omega_bar = k_.alpha2 * omega_bar_ + w * k_.inv_nq;
    const SVec dw = w - omega_bar;
    const SVec dP = stack<3>(
        {A3(-(t * (2 * p.p01 + t * p.p11))), A3(-(c * (2 * p.p12 + c * p.p22))), A3::Zero()});
    q_new = (k_.alpha2 * q_ + dP * k_.inv_nq + dw.cwiseProduct(dw) * k_.inv_nq1).cwiseAbs();
    r_new = stack<2>({A3(r00.abs()), A3(r11.abs())});
    e_bar = stack<2>({eb0, eb1});
  }
  if (!detail::all_finite(x_new, q_new, r_new, e_bar, omega_bar, p.p00, p.p01, p.p02, p.p11,
                          p.p12, p.p22)) {
    return Status::kNumericalFailure;
  }
  x_ = x_new;
  cov_ = p;
  q_ = q_new;
  r_ = r_new;
  e_bar_ = e_bar;
  omega_bar_ = omega_bar;
  guarded_ += guarded ? 1 : 0;
  scatter();
  return Status::kOk;
}

template <typename Scalar, bool kJosephForm, int N>
Status AkfDecoupled<Scalar, kJosephForm, N>::predict(const JVec& u) noexcept {
  if (!u.allFinite()) return Status::kNonFiniteInput;
  A3 xm0, xm1, xm2;
  Cov m;
  propagate(u.array(), xm0, xm1, xm2, m);
  const SVec x_new = stack<3>({xm0, xm1, xm2});
  if (!detail::all_finite(x_new, m.p00, m.p01, m.p02, m.p11, m.p12, m.p22)) {
    return Status::kNumericalFailure;
  }
  x_ = x_new;
  cov_ = m;
  scatter();
  return Status::kOk;
}

extern template class AkfDecoupled<double, detail::kJosephUpdate<double>, 1>;
extern template class AkfDecoupled<double, detail::kJosephUpdate<double>, 3>;
extern template class AkfDecoupled<double, detail::kJosephUpdate<double>, 6>;
extern template class AkfDecoupled<float, detail::kJosephUpdate<float>, 1>;
extern template class AkfDecoupled<float, detail::kJosephUpdate<float>, 3>;
extern template class AkfDecoupled<float, detail::kJosephUpdate<float>, 6>;

}  // namespace deltaest
