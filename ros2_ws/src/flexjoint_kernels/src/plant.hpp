// The simulated robot: eq (30) and its RK4 integration under zero-order hold, plant.FlexJointPlant in C++
// with the same arithmetic (constraint force by the Cholesky elimination of contact.py).
#pragma once

#include "linear.hpp"
#include "maps.hpp"
#include "robot.hpp"

namespace fjk {

class Plant {
 public:
  /// constraint: m rows (an empty MapSet for an unconstrained robot); h_s: sample period; substeps >= 1.
  Plant(const Robot& robot, MapSet constraint, double h_s, int substeps);

  int n() const { return n_; }
  int m() const { return m_; }
  /// theta_dd, psi_dd (n each) and lambda (m) of eq (30) at the state y = [theta; theta'; psi; psi'].
  void accelerations(const double* y, CRef torque, double t_s, VectorXd& theta_dd, VectorXd& psi_dd,
                     VectorXd& lambda);
  /// One sampling period with the torque held (RK4, `substeps` steps): y (4n) at t_s into y_next (4n).
  void step(CRef y, CRef torque, double t_s, Eigen::Ref<VectorXd> y_next);

 private:
  void derivative(const VectorXd& y, CRef torque, double t_s, VectorXd& dy);

  Robot robot_;
  MapSet constraint_;
  int n_, m_;
  double h_s_;
  int substeps_;
  bool has_D_, has_D_r_;
  VectorXd inv_I_r_;
  ConstrainedSolver contact_;
  Kinematics kin_;
  MapTerms terms_;
  MatrixXd M_;
  VectorXd theta_, theta_dot_, psi_, psi_dot_, Q_, elastic_, f_, bias_, theta_dd_, psi_dd_, lambda_;
  VectorXd yc_, ys_, k1_, k2_, k3_, k4_;
};

}  // namespace fjk
