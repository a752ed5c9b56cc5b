#include "controller.hpp"

#include "blas_order.hpp"

#include <chrono>
#include <cmath>
#include <limits>

namespace fjk {

namespace {
using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }
}  // namespace

StepLayout::StepLayout(int n_, int m_) : n(n_), m(m_) {
  const int c = n - m;
  int at = 0;
  auto take = [&at](int k) { const int o = at; at += k; return o; };
  torque = take(n);
  y = take(c);
  y_dot = take(c);
  y_desired = take(c);
  lambda_used = take(m);
  lambda_desired = take(m);
  z = take(c);
  gamma = take(m);
  psi_consistent = take(n);
  theta_dot_next = take(n);
  psi_dot_next = take(n);
  iterations = take(1);
  residual = take(1);
  saturated = take(1);
  compute_time_s = take(1);
  parts = take(5);  // dynamics, consistency_and_force, command_generators, iteration, rotor_and_torque [s]
  size = at;
}

Controller::Controller(const Robot& robot, MapSet maps, int m, const MatrixXd& motion_gains,
                       std::vector<Profile> motion, const MatrixXd& force_gains, std::vector<Profile> force,
                       ControllerSettings settings)
    : robot_(robot), maps_(std::move(maps)), n_(robot.n()), m_(m), cfg_(std::move(settings)), layout_(n_, m_),
      z_gen_(motion_gains, std::move(motion), 2, cfg_.h_s), g_gen_(force_gains, std::move(force), 0, cfg_.h_s),
      contact_(n_, m_), lu_(n_), kin_(n_), terms_(n_, n_) {
  const int n = n_, c = n_ - m_;
  if (maps_.rows() != n) throw std::invalid_argument("controller: constraint and task rows must add up to n");
  if (m_ < 0 || m_ > n) throw std::invalid_argument("controller: 0 <= m <= n");
  if (z_gen_.channels() != c || g_gen_.channels() != m_)
    throw std::invalid_argument("controller: n - m motion channels and m force channels");
  if (cfg_.torque_limit_nm.size() != 0 && cfg_.torque_limit_nm.size() != n)
    throw std::invalid_argument("controller: torque limit of n values or none");
  M_ = M1_ = A_ = Jn_ = MatrixXd::Zero(n, n);
  E_iter_ = MatrixXd::Zero(m_, n);
  yd_ = MatrixXd::Zero(5, c);
  ld_ = MatrixXd::Zero(4, m_);  // rows lambda, lambda', lambda'' and an unused zero row (4 rows in)
  for (VectorXd* v : {&Q_, &Q1_, &S_, &spring_damping_, &link_force_, &psi_k_, &f_, &b_, &v_, &v_new_, &d_, &q_,
                      &increment_prev_, &psi_dot_next_, &torque_, &F_, &F_pert_, &v_pert_, &theta_dd_, &tmp_,
                      &z_rows_})
    *v = VectorXd::Zero(n);
  for (VectorXd* v : {&bias_g_, &lam_k_, &lam_prev_, &lam_rate_, &e_f_, &e_f_dot_, &gamma_next_}) *v = VectorXd::Zero(m_);
  for (VectorXd* v : {&e_, &e_dot_, &z_next_, &y_k_, &y_dot_k_}) *v = VectorXd::Zero(c);
  const RobotSpec& s = robot_.spec();
  K_h_D_ = s.K * cfg_.h_s + s.D;
  iteration_counts_.assign(cfg_.max_iterations + 1, 0);
}

const MapTerms& Controller::evaluate_maps(CRef theta, CRef theta_dot, double t_s) {
  robot_.kinematics(theta, theta_dot, kin_);
  maps_.evaluate(kin_, t_s, terms_);
  return terms_;
}

void Controller::reset(double t_s, const VectorXd& z0, const VectorXd& z0_rate, const VectorXd& gamma0,
                       const VectorXd& gamma0_rate) {
  z_gen_.reset(t_s, z0, z0_rate);
  g_gen_.reset(t_s, gamma0, gamma0_rate);
  has_increment_ = false;
  has_lam_prev_ = gamma0_rate.size() != 0;
  if (has_lam_prev_) lam_prev_ = gamma0 - cfg_.h_s * gamma0_rate;
}

// A = R + h R', b = R theta'_k + h ([0; z_{k+1}] - [G'; H']) with the maps at (theta + h v, v, t_{k+1})
void Controller::iteration_terms(const VectorXd& v, double t_next, CRef theta, CRef theta_dot) {
  const double h = cfg_.h_s;
  q_ = theta + h * v;
  evaluate_maps(q_, v, t_next);
  A_ = terms_.jac_dot * h;
  A_ += terms_.jac;
  matvec_like_numpy(terms_.jac, theta_dot, b_);
  b_ += h * (z_rows_ - terms_.rate_dot);
}

bool Controller::iterate_functional(CRef theta, CRef theta_dot, double t_next, int& iterations,
                                    double& residual) {
  residual = std::numeric_limits<double>::infinity();
  for (iterations = 1; iterations <= cfg_.max_iterations; ++iterations) {
    iteration_terms(v_, t_next, theta, theta_dot);  // eq (29) times h: (R + h R') v = b
    E_iter_ = terms_.jac.topRows(m_);
    lu_.compute(A_);
    v_new_ = lu_.solve(b_);
    d_ = v_new_ - v_;
    residual = std::sqrt(d_.dot(d_));
    v_ = v_new_;
    if (residual < cfg_.tolerance) return true;
  }
  iterations = cfg_.max_iterations;
  return false;
}

// Newton's method on F(v) = A(v) v - b(v) = 0, the Jacobian dF/dv by forward differences (n + 1 evaluations
// of the maps per iterate); the same residual |v_new - v| and tolerance as the functional iteration.
bool Controller::iterate_newton(CRef theta, CRef theta_dot, double t_next, int& iterations,
                                double& residual) {
  const double step_scale = std::sqrt(std::numeric_limits<double>::epsilon());
  residual = std::numeric_limits<double>::infinity();
  for (iterations = 1; iterations <= cfg_.max_iterations; ++iterations) {
    for (int j = 0; j < n_; ++j) {
      const double delta = step_scale * std::max(1.0, std::abs(v_[j]));
      v_pert_ = v_;
      v_pert_[j] += delta;
      iteration_terms(v_pert_, t_next, theta, theta_dot);
      F_pert_.noalias() = A_ * v_pert_;
      F_pert_ -= b_;
      Jn_.col(j) = F_pert_;
      Jn_.col(j) /= delta;  // (F(v + delta e_j) - F(v)) / delta, completed below
    }
    iteration_terms(v_, t_next, theta, theta_dot);  // last: the buffers hold the maps at the iterate
    E_iter_ = terms_.jac.topRows(m_);
    F_.noalias() = A_ * v_;
    F_ -= b_;
    for (int j = 0; j < n_; ++j) {
      const double delta = step_scale * std::max(1.0, std::abs(v_[j]));
      Jn_.col(j) -= F_ / delta;
    }
    lu_.compute(Jn_);
    d_ = lu_.solve(F_);  // the Newton update is -d
    v_new_ = v_ - d_;
    residual = std::sqrt(d_.dot(d_));
    v_ = v_new_;
    if (residual < cfg_.tolerance) return true;
  }
  iterations = cfg_.max_iterations;
  return false;
}

int Controller::step(double t_s, CRef theta, CRef theta_dot, CRef psi, CRef psi_dot, CRef lambda_measured,
                     bool has_lambda, Eigen::Ref<VectorXd> out) {
  const Clock::time_point wall0 = Clock::now();
  const double h = cfg_.h_s;
  const int m = m_, c = n_ - m_;
  const RobotSpec& rs = robot_.spec();
  const ForceSource src = cfg_.force_source;
  const StepLayout& L = layout_;
  if (theta.size() != n_ || theta_dot.size() != n_ || psi.size() != n_ || psi_dot.size() != n_)
    throw std::invalid_argument("controller step: theta, theta_dot, psi, psi_dot need n values");
  if (out.size() != L.size) throw std::invalid_argument("controller step: output buffer of the layout's size");
  if (!std::isfinite(theta.sum() + theta_dot.sum() + psi_dot.sum())) return kNonFiniteState;
  if (src == ForceSource::kRotorEncoder && !std::isfinite(psi.sum())) return kNonFiniteRotor;
  if (src == ForceSource::kMeasured &&
      (!has_lambda || lambda_measured.size() != m || !std::isfinite(lambda_measured.sum())))
    return kMissingForce;

  // 1. kinematics at the measured state, eqs (5a, 5b)
  evaluate_maps(theta, theta_dot, t_s);
  y_k_ = terms_.value.tail(c);
  matvec_like_numpy(terms_.jac.bottomRows(c), theta_dot, y_dot_k_);
  y_dot_k_ += terms_.rate.tail(c);
  robot_.mass_matrix(theta, M_);
  robot_.nonlinear_effects(theta, theta_dot, Q_);
  const Clock::time_point t1 = Clock::now();

  // 2. consistent rotor positions, eqs (24)-(26), with the previous commands z_k, Gamma_k
  matvec_like_numpy(terms_.jac_dot, theta_dot, S_);  // [E' theta' ; P' theta']
  S_ += terms_.rate_dot;
  bias_g_ = S_.head(m);  // E' theta' + G'
  S_ = -S_;
  S_.tail(c) += z_gen_.u();
  spring_damping_ = rs.D.cwiseProduct(theta_dot - psi_dot);
  lu_.compute(terms_.jac);
  tmp_ = lu_.solve(S_);
  matvec_like_numpy(M_, tmp_, link_force_);
  link_force_ += Q_;
  link_force_ += spring_damping_;
  link_force_.noalias() += terms_.jac.topRows(m).transpose() * g_gen_.u();
  psi_k_ = theta + link_force_.cwiseQuotient(rs.K);

  // 3. contact force fed back, eq (28) (sign as derived from eqs (1), (3b); see contact.py)
  if (src == ForceSource::kMeasured) {
    lam_k_ = lambda_measured;
  } else {
    if (src == ForceSource::kRotorEncoder)
      f_ = -(Q_ + spring_damping_ + rs.K.cwiseProduct(theta - psi));
    else  // psi_k of eq (26): K (theta - psi_k) = -link_force, used as such (no cancellation of theta)
      f_ = -(Q_ + spring_damping_ - link_force_);
    contact_.solve(M_, terms_.jac, f_, bias_g_, theta_dd_, lam_k_);
  }
  const Clock::time_point t2 = Clock::now();

  // 4. command generators, eqs (21), (23)
  fill_profiles(z_gen_.profiles(), t_s, yd_, 5);
  fill_profiles(g_gen_.profiles(), t_s, ld_, 3);
  e_ = yd_.row(0).transpose() - y_k_;
  e_dot_ = yd_.row(1).transpose() - y_dot_k_;
  z_gen_.step(t_s, yd_, e_, e_dot_);
  z_next_ = z_gen_.u();
  e_f_ = ld_.row(0).transpose() - lam_k_;
  // force error rate: enters only the constants at a discontinuity; lambda' from the last two samples
  if (has_lam_prev_)
    lam_rate_ = (lam_k_ - lam_prev_) / h;
  else
    lam_rate_ = ld_.row(1).transpose();
  lam_prev_ = lam_k_;
  has_lam_prev_ = true;
  e_f_dot_ = ld_.row(1).transpose() - lam_rate_;
  g_gen_.step(t_s, ld_, e_f_, e_f_dot_);
  gamma_next_ = g_gen_.u();
  const Clock::time_point t3 = Clock::now();

  // 5. theta'_{k+1} from eq (29)
  const double t_next = t_s + h;
  z_rows_.head(m).setZero();
  z_rows_.tail(c) = z_next_;
  if (cfg_.warm_start && has_increment_)
    v_ = theta_dot + increment_prev_;  // repeat the last step's increment theta'_{k+1} - theta'_k
  else
    v_ = theta_dot;  // the paper's start
  int iterations = 0;
  double residual = 0.0;
  const bool converged = cfg_.iteration == Iteration::kNewton
                             ? iterate_newton(theta, theta_dot, t_next, iterations, residual)
                             : iterate_functional(theta, theta_dot, t_next, iterations, residual);
  out[L.iterations] = iterations;
  out[L.residual] = residual;
  if (!converged) return kNotConverged;
  iteration_counts_[iterations] += 1;
  increment_prev_ = v_ - theta_dot;
  has_increment_ = true;
  const Clock::time_point t4 = Clock::now();

  // 6. rotor rates, eq (27), with M, Q at theta_k + h theta'_{k+1}
  q_ = theta + h * v_;
  robot_.mass_matrix(q_, M1_);
  robot_.nonlinear_effects(q_, v_, Q1_);
  d_ = v_ - theta_dot;
  matvec_like_numpy(M1_, d_, tmp_);
  tmp_ /= h;
  tmp_ += Q1_;
  tmp_.noalias() += E_iter_.transpose() * gamma_next_;
  tmp_ += rs.K.cwiseProduct(theta - psi_k_);
  psi_dot_next_ = v_ + tmp_.cwiseQuotient(K_h_D_);

  // 7. torque, eq (17)
  torque_ = rs.I_r.cwiseProduct(psi_dot_next_ - psi_dot) / h + rs.D_r.cwiseProduct(psi_dot_next_) -
            rs.D.cwiseProduct(v_ - psi_dot_next_) -
            rs.K.cwiseProduct(h * v_ + theta - h * psi_dot_next_ - psi_k_);
  bool saturated = false;
  if (cfg_.torque_limit_nm.size() == n_) {
    for (int i = 0; i < n_; ++i) {
      const double lim = cfg_.torque_limit_nm[i];
      const double clipped = std::min(std::max(torque_[i], -lim), lim);
      saturated = saturated || clipped != torque_[i];
      torque_[i] = clipped;
    }
  }
  const Clock::time_point t5 = Clock::now();

  out.segment(L.torque, n_) = torque_;
  out.segment(L.y, c) = y_k_;
  out.segment(L.y_dot, c) = y_dot_k_;
  out.segment(L.y_desired, c) = yd_.row(0).transpose();
  out.segment(L.lambda_used, m) = lam_k_;
  out.segment(L.lambda_desired, m) = ld_.row(0).transpose();
  out.segment(L.z, c) = z_next_;
  out.segment(L.gamma, m) = gamma_next_;
  out.segment(L.psi_consistent, n_) = psi_k_;
  out.segment(L.theta_dot_next, n_) = v_;
  out.segment(L.psi_dot_next, n_) = psi_dot_next_;
  out[L.saturated] = saturated ? 1.0 : 0.0;
  out[L.compute_time_s] = seconds(wall0, t5);
  out[L.parts + 0] = seconds(wall0, t1);
  out[L.parts + 1] = seconds(t1, t2);
  out[L.parts + 2] = seconds(t2, t3);
  out[L.parts + 3] = seconds(t3, t4);
  out[L.parts + 4] = seconds(t4, t5);
  return kOk;
}

}  // namespace fjk
