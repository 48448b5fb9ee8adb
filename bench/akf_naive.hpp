// akf_naive.hpp — the AKF of paper eqs. (9)–(23), (23R) transcribed literally with dense A_d, B_d, H:
// the benchmark baseline and the test oracle for the structured deltaest::Akf.
//
// Not part of the library. Same configuration, interface and results as deltaest::Akf (to
// rounding); every product is a full fixed-size matrix product, as a plain reading of the paper
// would write it.
#pragma once

#include <Eigen/Cholesky>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "deltaest/estimation/akf.hpp"

namespace deltaest::bench {

/// Plain transcription of eqs. (8)–(23), (23R). Same contract as deltaest::Akf.
template <typename Scalar>
class AkfNaive {
 public:
  using Config = AkfConfig<Scalar>;
  using V3 = Vec3<Scalar>;
  using HMat = Eigen::Matrix<Scalar, kMeasurements, kStates>;
  using BMat = Eigen::Matrix<Scalar, kStates, kJoints>;

  /// The paper's filter, as Akf().
  AkfNaive()
      : AkfNaive(Config(), DeltaRobot<Scalar>().nominal_inertia(), Scalar(kPaperSampleTime)) {}

  /// Throws ConfigException naming the bad field when Akf::validate() fails.
  AkfNaive(const Config& config, Scalar inertia, Scalar dt) : config_(config) {
    detail::require(Akf<Scalar>::validate(config, inertia, dt));
    const Scalar T = dt, Ti = dt / inertia;
    const Mat3<Scalar> I3 = Mat3<Scalar>::Identity();
    // Eq. (8).
    A_.setIdentity();
    A_.template block<3, 3>(0, 3) = T * I3;
    A_.template block<3, 3>(3, 6) = -Ti * I3;
    B_.setZero();
    B_.template block<3, 3>(3, 0) = Ti * I3;
    H_.setZero();
    H_.template leftCols<kMeasurements>().setIdentity();
    reset();
  }

  /// Eqs. 9–25 in order. Real-time safe: no allocation, no exceptions, bounded time.
  Status step(const MeasVec<Scalar>& z, const V3& u) noexcept {
    if (!z.allFinite() || !u.allFinite()) return Status::kNonFiniteInput;
    const Scalar NR = config_.n_r, NQ = config_.n_q;
    const StateVec<Scalar> xm = A_ * x_ + B_ * u;                              // (9)
    const StateMat<Scalar> Pm = A_ * P_ * A_.transpose() + Q_;                  // (10)
    const MeasVec<Scalar> e = z - H_ * xm;                                      // (11)
    const Scalar a1 = (NR - 1) / NR, a2 = (NQ - 1) / NQ;                        // (12)
    MeasVec<Scalar> e_bar = e_bar_;
    MeasMat<Scalar> Rk = R_;
    bool guarded = false;
    if (config_.adaptive) {
      e_bar = a1 * e_bar_ + e / NR;                                             // (13)
      const MeasVec<Scalar> d = e - e_bar;
      Rk = a1 * R_ + (d * d.transpose()) / (NR - 1) -                           // (14)-(15)
           (H_ * Pm * H_.transpose()) / NR;
      // The safeguard of deltaest::Akf::step: an R(k) that is not positive definite is
      // replaced by the biased estimate without the −H P⁻ Hᵀ/N_R term.
      if (Eigen::LLT<MeasMat<Scalar>>(Rk).info() != Eigen::Success) {
        Rk = a1 * R_ + (d * d.transpose()) / (NR - 1);
        guarded = true;
      }
    }
    const MeasMat<Scalar> S = H_ * Pm * H_.transpose() + Rk;
    const Eigen::LLT<MeasMat<Scalar>> llt(S);
    if (llt.info() != Eigen::Success) return Status::kNumericalFailure;
    const GainMat<Scalar> K = llt.solve((Pm * H_.transpose()).transpose()).transpose();  // (16)
    const StateVec<Scalar> x_new = xm + K * e;                                  // (17)
    const StateMat<Scalar> IKH = StateMat<Scalar>::Identity() - K * H_;
    // (18), or its Joseph form where deltaest::Akf uses it (float: detail::kJosephUpdate).
    const StateMat<Scalar> Pu = detail::kJosephUpdate<Scalar>
                                    ? StateMat<Scalar>(IKH * Pm * IKH.transpose() +
                                                       K * Rk * K.transpose())
                                    : StateMat<Scalar>(IKH * Pm);
    const StateMat<Scalar> P_new = (Pu + Pu.transpose()) / Scalar(2);
    StateMat<Scalar> Q_new = Q_;
    MeasMat<Scalar> R_new = R_;
    StateVec<Scalar> omega_bar = omega_bar_;
    if (config_.adaptive) {
      const StateVec<Scalar> w = x_new - xm;                                    // (19)
      omega_bar = a2 * omega_bar_ + w / NQ;                                     // (20)
      const StateVec<Scalar> dw = w - omega_bar;
      const StateMat<Scalar> Qk = a2 * Q_ +                                     // (21)-(22)
                                  (P_new - A_ * P_new * A_.transpose()) / NQ +
                                  (dw * dw.transpose()) / (NQ - 1);
      Q_new = StateMat<Scalar>(Qk.diagonal().cwiseAbs().asDiagonal());        // (23)
      R_new = MeasMat<Scalar>(Rk.diagonal().cwiseAbs().asDiagonal());         // (23R)
    }
    if (!x_new.allFinite() || !P_new.allFinite() || !Q_new.allFinite() || !R_new.allFinite() ||
        !e_bar.allFinite() || !omega_bar.allFinite()) {
      return Status::kNumericalFailure;
    }
    x_ = x_new;
    P_ = P_new;
    Q_ = Q_new;
    R_ = R_new;
    e_bar_ = e_bar;
    omega_bar_ = omega_bar;
    guarded_ += guarded ? 1 : 0;
    return Status::kOk;
  }

  /// Eqs. 9–10 only (P⁻ symmetrised). Real-time safe: no allocation, no exceptions, bounded time.
  Status predict(const V3& u) noexcept {
    if (!u.allFinite()) return Status::kNonFiniteInput;
    const StateVec<Scalar> xm = A_ * x_ + B_ * u;
    const StateMat<Scalar> Pm = A_ * P_ * A_.transpose() + Q_;
    const StateMat<Scalar> Ps = (Pm + Pm.transpose()) / Scalar(2);
    if (!xm.allFinite() || !Ps.allFinite()) return Status::kNumericalFailure;
    x_ = xm;
    P_ = Ps;
    return Status::kOk;
  }

  void reset() noexcept {
    x_ = config_.x0;
    P_ = config_.p0.asDiagonal();
    Q_ = config_.q0.asDiagonal();
    R_ = config_.r0.asDiagonal();
    e_bar_ = config_.e_bar0;
    omega_bar_ = config_.omega_bar0;
    q_ = Q_.diagonal();
    r_ = R_.diagonal();
    guarded_ = 0;
  }

  const StateVec<Scalar>& x() const noexcept { return x_; }
  V3 estimate() const noexcept { return x_.template tail<kJoints>(); }
  const StateMat<Scalar>& P() const noexcept { return P_; }
  const StateVec<Scalar>& q_diag() const noexcept { q_ = Q_.diagonal(); return q_; }
  const MeasVec<Scalar>& r_diag() const noexcept { r_ = R_.diagonal(); return r_; }
  const MeasVec<Scalar>& e_bar() const noexcept { return e_bar_; }
  const StateVec<Scalar>& omega_bar() const noexcept { return omega_bar_; }
  const Config& config() const noexcept { return config_; }
  std::int64_t guarded_samples() const noexcept { return guarded_; }  ///< as Akf's

 private:
  Config config_;
  StateMat<Scalar> A_;
  BMat B_;
  HMat H_;
  StateVec<Scalar> x_;
  StateMat<Scalar> P_;
  StateMat<Scalar> Q_;
  MeasMat<Scalar> R_;
  MeasVec<Scalar> e_bar_;
  StateVec<Scalar> omega_bar_;
  mutable StateVec<Scalar> q_;  // views of diag(Q_), diag(R_) for the shared interface
  mutable MeasVec<Scalar> r_;
  std::int64_t guarded_ = 0;
};

}  // namespace deltaest::bench
