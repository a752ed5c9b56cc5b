// Contact force of a constrained robot by the Cholesky elimination of contact.py (eqs 28 and 30):
//   M theta_dd = f - E^T lambda,  E theta_dd + bias = 0
//   => lambda = (E M^-1 E^T)^-1 (E M^-1 f + bias),  theta_dd = M^-1 (f - E^T lambda).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "types.hpp"

namespace fjk {

class ConstrainedSolver {
 public:
  ConstrainedSolver(int n, int m);
  /// theta_dd (n) and lambda (m) from M (n, n), E: the first m rows of jac, f (n), bias (m).
  /// Throws LinAlgError if M is not positive definite or E M^-1 E^T is singular.
  void solve(const MatrixXd& M, const MatrixXd& jac, const VectorXd& f, const VectorXd& bias, VectorXd& theta_dd,
             VectorXd& lambda);

 private:
  int n_, m_;
  Eigen::LLT<MatrixXd> llt_;
  Eigen::PartialPivLU<MatrixXd> lu_;
  VectorXd a_free_, w_, rhs_;
  MatrixXd Et_, W_, EW_;
};

}  // namespace fjk
