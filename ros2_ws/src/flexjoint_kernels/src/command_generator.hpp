// Command generators of section 3, eqs (20)-(23): command_generator.CommandGenerator in C++, with the same
// arithmetic in the same order (results agree with the Python reference to rounding). Each channel is
// u = A + B (t - t_0) + F, F the gain-weighted levels [e', e, I1, I2, I3] plus the feed-forward; the
// constants A, B absorb the jumps of the desired profile at segment boundaries and at the start, so that
// u and its rate stay continuous (see command_generator.py's docstring for the derivation).
#pragma once

#include <array>
#include <vector>

#include "trajectory.hpp"

namespace fjk {

class CommandGenerator {
 public:
  /// gains (5, c): levels [e', e, I1, I2, I3] per channel; feedforward_order 2 (motion) or 0 (force).
  CommandGenerator(const MatrixXd& gains, std::vector<Profile> profiles, int feedforward_order, double h_s);

  int channels() const { return c_; }
  /// (Re)start every channel at t_s from the command u0 and its rate u0_rate (empty: zero).
  void reset(double t_s, const VectorXd& u0, const VectorXd& u0_rate);
  /// Advance to sample k and write u_{k+1} into u(). desired: (>= 4, c) derivatives at t_k, column-major.
  void step(double t_k, const MatrixXd& desired, const VectorXd& e, const VectorXd& e_dot);
  /// u_k: the command answering the previous sample.
  const VectorXd& u() const { return u_; }
  const std::vector<Profile>& profiles() const { return profiles_; }

 private:
  void absorb_jumps(double t_k, const MatrixXd& desired, const VectorXd& e, const VectorXd& e_dot);
  void jump(int i, const double* d_new, const double* d_old, double& dF, double& dF_rate) const;
  double F(int i, double e, double e_dot, double ff_value) const;
  void update_next_time();

  int c_;
  double h_;
  int ff_;
  std::vector<Profile> profiles_;
  std::vector<std::vector<double>> bounds_;
  std::vector<int> next_bound_;
  std::vector<std::array<double, 5>> g_;
  std::vector<std::array<double, 3>> I_;
  std::vector<double> A_, B_, u_rate_;
  VectorXd u_;
  double t0_ = 0.0, t_prev_ = 0.0, next_time_ = 0.0;
  bool started_ = false;
};

}  // namespace fjk
