#include "plant.hpp"

#include "blas_order.hpp"

namespace fjk {

Plant::Plant(const Robot& robot, MapSet constraint, double h_s, int substeps)
    : robot_(robot), constraint_(std::move(constraint)), n_(robot.n()), m_(constraint_.rows()), h_s_(h_s),
      substeps_(substeps), contact_(n_, m_), kin_(n_), terms_(m_, n_) {
  if (!(h_s > 0.0)) throw std::invalid_argument("plant: h_s > 0");
  if (substeps < 1) throw std::invalid_argument("plant: substeps >= 1");
  const RobotSpec& s = robot_.spec();
  has_D_ = (s.D.array() != 0.0).any();
  has_D_r_ = (s.D_r.array() != 0.0).any();
  inv_I_r_ = s.I_r.cwiseInverse();
  M_ = MatrixXd::Zero(n_, n_);
  for (VectorXd* v : {&theta_, &theta_dot_, &psi_, &psi_dot_, &Q_, &elastic_, &f_, &theta_dd_, &psi_dd_})
    *v = VectorXd::Zero(n_);
  bias_ = lambda_ = VectorXd::Zero(m_);
  for (VectorXd* v : {&yc_, &ys_, &k1_, &k2_, &k3_, &k4_}) *v = VectorXd::Zero(4 * n_);
}

void Plant::accelerations(const double* y, CRef torque, double t_s, VectorXd& theta_dd,
                          VectorXd& psi_dd, VectorXd& lambda) {
  const int n = n_;
  const RobotSpec& s = robot_.spec();
  theta_ = Eigen::Map<const VectorXd>(y, n);
  theta_dot_ = Eigen::Map<const VectorXd>(y + n, n);
  psi_ = Eigen::Map<const VectorXd>(y + 2 * n, n);
  psi_dot_ = Eigen::Map<const VectorXd>(y + 3 * n, n);
  robot_.mass_matrix(theta_, M_);
  robot_.nonlinear_effects(theta_, theta_dot_, Q_);
  elastic_ = s.K.cwiseProduct(theta_ - psi_);  // K (theta - psi) + D (theta_dot - psi_dot)
  if (has_D_) elastic_ += s.D.cwiseProduct(theta_dot_ - psi_dot_);
  f_ = -(Q_ + elastic_);
  if (m_) {
    robot_.kinematics(theta_, theta_dot_, kin_);
    constraint_.evaluate(kin_, t_s, terms_);
    matvec_like_numpy(terms_.jac_dot, theta_dot_, bias_);  // E_dot theta_dot + G_dot
    bias_ += terms_.rate_dot;
  }
  contact_.solve(M_, terms_.jac, f_, bias_, theta_dd, lambda);
  psi_dd = torque + elastic_;
  if (has_D_r_) psi_dd -= s.D_r.cwiseProduct(psi_dot_);
  psi_dd = psi_dd.cwiseProduct(inv_I_r_);
}

void Plant::derivative(const VectorXd& y, CRef torque, double t_s, VectorXd& dy) {
  const int n = n_;
  accelerations(y.data(), torque, t_s, theta_dd_, psi_dd_, lambda_);
  dy.segment(0, n) = y.segment(n, n);
  dy.segment(n, n) = theta_dd_;
  dy.segment(2 * n, n) = y.segment(3 * n, n);
  dy.segment(3 * n, n) = psi_dd_;
}

void Plant::step(CRef y, CRef torque, double t_s, Eigen::Ref<VectorXd> y_next) {
  if (y.size() != 4 * n_ || torque.size() != n_ || y_next.size() != 4 * n_)
    throw std::invalid_argument("plant step: a state of 4 n values and n torques");
  const double h = h_s_ / substeps_;
  const double half = 0.5 * h;
  const double sixth = h / 6.0;
  yc_ = y;
  for (int i = 0; i < substeps_; ++i) {
    const double t = t_s + i * h;
    derivative(yc_, torque, t, k1_);
    ys_ = yc_ + half * k1_;
    derivative(ys_, torque, t + half, k2_);
    ys_ = yc_ + half * k2_;
    derivative(ys_, torque, t + half, k3_);
    ys_ = yc_ + h * k3_;
    derivative(ys_, torque, t + h, k4_);
    yc_ = yc_ + sixth * (k1_ + 2.0 * (k2_ + k3_) + k4_);
  }
  y_next = yc_;
}

}  // namespace fjk
