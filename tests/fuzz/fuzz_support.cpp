// fuzz_support.cpp — the parts of fuzz_input.hpp compiled once for all harnesses.
#include <Eigen/Eigenvalues>

#include "fuzz_input.hpp"

namespace deltaest::fuzz {

bool eigenvalues(const Eigen::Matrix<double, kStates, kStates>& P,
                 Eigen::Matrix<double, kStates, 1>& values) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kStates, kStates>> eig(
      P, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return false;
  values = eig.eigenvalues();
  return true;
}

}  // namespace deltaest::fuzz
