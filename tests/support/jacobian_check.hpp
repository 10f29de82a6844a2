#pragma once
/// Jacobian check against central differences (after basalt-headers test_utils.h):
/// EXPECT-fails with the worst entry when the analytic and numeric Jacobians differ.
#include <functional>
#include <sstream>

#include <Eigen/Core>
#include <gtest/gtest.h>

namespace parallax::test {

/// f maps an N-vector to an M-vector; J is its analytic M×N Jacobian at x.
/// Passes iff |J - J_num| ≤ abs_tol + rel_tol·|J_num| entry-wise, with J_num by central
/// differences of step h.
inline ::testing::AssertionResult jacobian_matches(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                                   const Eigen::VectorXd& x, const Eigen::MatrixXd& J, double h = 1e-6,
                                                   double abs_tol = 1e-6, double rel_tol = 1e-4) {
  const Eigen::VectorXd f0 = f(x);
  if (J.rows() != f0.size() || J.cols() != x.size()) {
    return ::testing::AssertionFailure() << "Jacobian is " << J.rows() << "x" << J.cols() << ", expected " << f0.size()
                                         << "x" << x.size();
  }
  Eigen::MatrixXd J_num(f0.size(), x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    Eigen::VectorXd xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    J_num.col(i) = (f(xp) - f(xm)) / (2 * h);
  }
  double worst = 0;
  Eigen::Index wr = 0, wc = 0;
  for (Eigen::Index r = 0; r < J.rows(); ++r) {
    for (Eigen::Index c = 0; c < J.cols(); ++c) {
      const double err = std::abs(J(r, c) - J_num(r, c)) - (abs_tol + rel_tol * std::abs(J_num(r, c)));
      if (err > worst || !std::isfinite(J(r, c))) {
        worst = std::isfinite(J(r, c)) ? err : 1e300;
        wr = r;
        wc = c;
      }
    }
  }
  if (worst > 0) {
    std::ostringstream os;
    os << "Jacobian mismatch at (" << wr << "," << wc << "): analytic " << J(wr, wc) << " vs numeric " << J_num(wr, wc)
       << "\nanalytic:\n"
       << J << "\nnumeric:\n"
       << J_num;
    return ::testing::AssertionFailure() << os.str();
  }
  return ::testing::AssertionSuccess();
}

}  // namespace parallax::test
