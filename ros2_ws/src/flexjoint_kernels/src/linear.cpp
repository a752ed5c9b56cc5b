#include "linear.hpp"

#include "blas_order.hpp"

namespace fjk {

ConstrainedSolver::ConstrainedSolver(int n, int m)
    : n_(n), m_(m), llt_(n), lu_(m), a_free_(n), w_(n), rhs_(m), Et_(n, m), W_(n, m), EW_(m, m) {}

void ConstrainedSolver::solve(const MatrixXd& M, const MatrixXd& jac, const VectorXd& f, const VectorXd& bias,
                              VectorXd& theta_dd, VectorXd& lambda) {
  llt_.compute(M);
  if (llt_.info() != Eigen::Success) throw LinAlgError("contact: mass matrix M is not positive definite");
  a_free_ = llt_.solve(f);  // M^-1 f, the acceleration without contact force
  if (m_ == 0) {
    theta_dd = a_free_;
    return;
  }
  if (m_ == 1) {  // the common case: scalar E M^-1 E^T
    w_ = llt_.solve(jac.row(0).transpose());  // M^-1 E^T
    const double a = dot_like_numpy(jac.row(0), w_);
    if (!(a > 0.0)) throw LinAlgError("contact: E M^-1 E^T is singular (constraint Jacobian is zero)");
    const double lam = (dot_like_numpy(jac.row(0), a_free_) + bias[0]) / a;
    lambda[0] = lam;
    theta_dd = a_free_ - w_ * lam;
    return;
  }
  Et_ = jac.topRows(m_).transpose();
  W_ = llt_.solve(Et_);  // M^-1 E^T (n, m)
  EW_.noalias() = jac.topRows(m_) * W_;
  rhs_.noalias() = jac.topRows(m_) * a_free_;
  rhs_ += bias;
  lu_.compute(EW_);
  lambda = lu_.solve(rhs_);
  theta_dd = a_free_;
  theta_dd.noalias() -= W_ * lambda;
}

}  // namespace fjk
