#include "command_generator.hpp"

#include <algorithm>
#include <limits>

namespace fjk {

CommandGenerator::CommandGenerator(const MatrixXd& gains, std::vector<Profile> profiles, int feedforward_order,
                                   double h_s)
    : c_(static_cast<int>(gains.cols())), h_(h_s), ff_(feedforward_order), profiles_(std::move(profiles)) {
  if (gains.rows() != 5) throw std::invalid_argument("command generator: gains must have 5 rows");
  if (static_cast<int>(profiles_.size()) != c_) throw std::invalid_argument("command generator: one profile per channel");
  if (ff_ != 0 && ff_ != 2) throw std::invalid_argument("command generator: feed-forward order 0 or 2");
  for (const Profile& p : profiles_) bounds_.push_back(p.boundaries());
  next_bound_.assign(c_, 0);
  g_.resize(c_);
  for (int i = 0; i < c_; ++i)
    for (int r = 0; r < 5; ++r) g_[i][r] = gains(r, i);
  I_.assign(c_, {0.0, 0.0, 0.0});
  A_.assign(c_, 0.0);
  B_.assign(c_, 0.0);
  u_rate_.assign(c_, 0.0);
  u_ = VectorXd::Zero(c_);
}

void CommandGenerator::reset(double t_s, const VectorXd& u0, const VectorXd& u0_rate) {
  for (int i = 0; i < c_; ++i) {
    u_[i] = u0[u0.size() == 1 ? 0 : i];
    u_rate_[i] = u0_rate.size() == 0 ? 0.0 : u0_rate[u0_rate.size() == 1 ? 0 : i];
    I_[i] = {0.0, 0.0, 0.0};
    A_[i] = 0.0;
    B_[i] = 0.0;
  }
  t0_ = t_prev_ = t_s;
  for (int i = 0; i < c_; ++i) {  // boundaries at or before t_s are part of the start
    const auto& b = bounds_[i];
    next_bound_[i] = static_cast<int>(std::upper_bound(b.begin(), b.end(), t_s + kTimeToleranceS) - b.begin());
  }
  update_next_time();
  started_ = false;
}

void CommandGenerator::update_next_time() {
  next_time_ = std::numeric_limits<double>::infinity();
  for (int i = 0; i < c_; ++i)
    if (next_bound_[i] < static_cast<int>(bounds_[i].size())) next_time_ = std::min(next_time_, bounds_[i][next_bound_[i]]);
}

void CommandGenerator::jump(int i, const double* d_new, const double* d_old, double& dF, double& dF_rate) const {
  const double h = h_;
  const auto& g = g_[i];
  double dd[4];
  for (int r = 0; r < 4; ++r) dd[r] = d_new[r] - d_old[r];
  const double de = dd[0], de_dot = dd[1], de_ddot = dd[2];
  // the part of this step's integral update that used the new e (backward-Euler cascade)
  const double dI1 = h * de;
  const double dI2 = h * dI1;
  const double dI3 = h * dI2;
  dF = dd[ff_] + g[0] * de_dot + g[1] * de + g[2] * dI1 + g[3] * dI2 + g[4] * dI3;
  // the increment the cascade makes over the next sample, with Delta e moving at Delta e'
  const double nI1 = dI1 + h * (de + h * de_dot);
  const double nI2 = dI2 + h * nI1;
  const double nI3 = dI3 + h * nI2;
  dF_rate = dd[ff_ + 1] + g[0] * de_ddot + g[1] * (de_dot + 0.5 * h * de_ddot) +
            (g[2] * (nI1 - dI1) + g[3] * (nI2 - dI2) + g[4] * (nI3 - dI3)) / h;
}

double CommandGenerator::F(int i, double e, double e_dot, double ff_value) const {
  const double h = h_;
  const double I1 = I_[i][0] + h * e;
  const double I2 = I_[i][1] + h * I1;
  const double I3 = I_[i][2] + h * I2;
  const auto& g = g_[i];
  return ff_value + g[0] * e_dot + g[1] * e + g[2] * I1 + g[3] * I2 + g[4] * I3;
}

void CommandGenerator::absorb_jumps(double t_k, const MatrixXd& desired, const VectorXd& e, const VectorXd& e_dot) {
  const double h = h_;
  if (!started_) {
    // from "desired = measured" (e = e' = 0, feed-forward = u_0 and its rate u_0') to the trajectory:
    // u_1 = u_0 + h u_0' exactly, and the rate continues
    started_ = true;
    for (int i = 0; i < c_; ++i) {
      const double* d_new = desired.col(i).data();
      double d_old[4] = {d_new[0], d_new[1], d_new[2], d_new[3]};
      d_old[0] -= e[i];
      d_old[1] -= e_dot[i];
      if (ff_ == 2) {
        d_old[2] = u_[i];
        d_old[3] = u_rate_[i];
      }
      double dF = 0.0, dF_rate = 0.0;
      jump(i, d_new, d_old, dF, dF_rate);
      const double Fi = F(i, e[i], e_dot[i], desired(ff_, i));
      A_[i] = u_[i] + h * u_rate_[i] - Fi;  // with tau = t_k - t0 = 0 here: u_1 = A + F
      B_[i] = -dF_rate;
    }
    return;
  }
  const double tol = t_k + kTimeToleranceS;
  for (int i = 0; i < c_; ++i) {
    const auto& b = bounds_[i];
    int j = next_bound_[i];
    const int nb = static_cast<int>(b.size());
    if (j < nb && b[j] <= tol) {
      while (j < nb && b[j] <= tol) ++j;
      next_bound_[i] = j;
      const Profile& p = profiles_[i];
      double d_old[4];
      p.fill_piece(p.segment_index(t_prev_), t_k, d_old, 4, 1);
      double dF = 0.0, dF_rate = 0.0;
      jump(i, desired.col(i).data(), d_old, dF, dF_rate);
      A_[i] += -dF + dF_rate * (t_k - t0_);
      B_[i] -= dF_rate;
    }
  }
  update_next_time();
}

void CommandGenerator::step(double t_k, const MatrixXd& desired, const VectorXd& e, const VectorXd& e_dot) {
  const double h = h_;
  if (!started_ || t_k + kTimeToleranceS >= next_time_) absorb_jumps(t_k, desired, e, e_dot);
  const double tau = t_k - t0_;
  for (int i = 0; i < c_; ++i) {
    const double ei = e[i];
    auto& Ii = I_[i];
    Ii[0] += h * ei;  // backward-Euler cascade, eqs (21), (23)
    Ii[1] += h * Ii[0];
    Ii[2] += h * Ii[1];
    const auto& g = g_[i];
    const double Fi = desired(ff_, i) + g[0] * e_dot[i] + g[1] * ei + g[2] * Ii[0] + g[3] * Ii[1] + g[4] * Ii[2];
    const double u_new = A_[i] + B_[i] * tau + Fi;
    u_rate_[i] = (u_new - u_[i]) / h;
    u_[i] = u_new;
  }
  t_prev_ = t_k;
}

}  // namespace fjk
