#include "maps.hpp"

#include <cmath>
#include <sstream>

#include "blas_order.hpp"

namespace fjk {

PlaneConstraint::PlaneConstraint(const Vector3d& normal, double offset_m, double offset_rate_m_s)
    : normal_(normal), offset_m_(offset_m), offset_rate_m_s_(offset_rate_m_s) {}

void PlaneConstraint::evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const {
  out.value[row] = normal_.dot(kin.x) - (offset_m_ + offset_rate_m_s_ * t_s);
  out.jac.row(row).noalias() = normal_.transpose() * kin.J;
  out.rate[row] = -offset_rate_m_s_;
  out.jac_dot.row(row).noalias() = normal_.transpose() * kin.J_dot;
  out.rate_dot[row] = 0.0;
}

SphereConstraint::SphereConstraint(const Vector3d& center_m, double radius_m)
    : center_m_(center_m), radius_m_(radius_m) {
  if (!(radius_m > 0.0)) throw std::invalid_argument("SphereConstraint: radius_m must be > 0");
}

void SphereConstraint::evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const {
  const Vector3d r = kin.x - center_m_;
  const double rho = std::sqrt(dot_like_numpy(r, r));
  if (!(rho > 1e-12 * radius_m_)) {
    std::ostringstream msg;
    msg << "SphereConstraint: end point at the centre [" << center_m_.transpose() << "]; the normal is undefined";
    throw std::invalid_argument(msg.str());
  }
  const Vector3d u = r / rho;
  const Vector3d u_dot = (kin.x_dot - u * dot_like_numpy(u, kin.x_dot)) / rho;
  out.value[row] = rho - radius_m_;
  out.jac.row(row).noalias() = u.transpose() * kin.J;
  out.rate[row] = 0.0;
  out.jac_dot.row(row).noalias() = u_dot.transpose() * kin.J;
  out.jac_dot.row(row).noalias() += u.transpose() * kin.J_dot;
  out.rate_dot[row] = 0.0;
}

CylinderConstraint::CylinderConstraint(const Vector3d& center_m, const Vector3d& axis, double radius_m)
    : center_m_(center_m), axis_(axis), radius_m_(radius_m) {
  if (!(radius_m > 0.0)) throw std::invalid_argument("CylinderConstraint: radius_m must be > 0");
}

void CylinderConstraint::evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const {
  const Vector3d& a = axis_;
  const Vector3d d = kin.x - center_m_;
  const Vector3d q = d - a * dot_like_numpy(a, d);
  const double rho = std::sqrt(dot_like_numpy(q, q));
  if (!(rho > 1e-12 * radius_m_))
    throw std::invalid_argument("CylinderConstraint: end point on the axis; the normal is undefined");
  const Vector3d u = q / rho;
  const Vector3d q_dot = kin.x_dot - a * dot_like_numpy(a, kin.x_dot);
  const Vector3d u_dot = (q_dot - u * dot_like_numpy(u, q_dot)) / rho;
  out.value[row] = rho - radius_m_;
  out.jac.row(row).noalias() = u.transpose() * kin.J;
  out.rate[row] = 0.0;
  out.jac_dot.row(row).noalias() = u_dot.transpose() * kin.J;
  out.jac_dot.row(row).noalias() += u.transpose() * kin.J_dot;
  out.rate_dot[row] = 0.0;
}

namespace {
Matrix3d skew(const Vector3d& a) {
  Matrix3d S;
  S << 0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0;
  return S;
}
/// L(E) = 1/2 (tr(E) I - E): s' = L(E) w_r
Matrix3d rate_matrix(const Matrix3d& E) {
  Matrix3d L = E * -0.5;
  const double half_trace = 0.5 * (E(0, 0) + E(1, 1) + E(2, 2));
  for (int i = 0; i < 3; ++i) L(i, i) += half_trace;
  return L;
}
}  // namespace

OrientationTask::OrientationTask(const Matrix3d& reference_rotation, const std::vector<int>& rows)
    : R_ref_t_(reference_rotation.transpose()), rows_(rows) {
  for (int r : rows_)
    if (r < 0 || r > 2) throw std::invalid_argument("OrientationTask: rows in 0..2");
}

void OrientationTask::evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const {
  const Matrix3d E = R_ref_t_ * kin.R;
  const Vector3d w_r = R_ref_t_ * (kin.J_w * kin.theta_dot);  // angular velocity in the reference axes
  const Matrix3d E_dot = skew(w_r) * E;                        // E' = [w_r]x E
  const Vector3d s(0.5 * (E(2, 1) - E(1, 2)), 0.5 * (E(0, 2) - E(2, 0)), 0.5 * (E(1, 0) - E(0, 1)));
  const Matrix3d L = rate_matrix(E), L_dot = rate_matrix(E_dot);
  const int n = static_cast<int>(kin.J.cols());
  for (size_t r = 0; r < rows_.size(); ++r) {
    const int i = rows_[r], o = row + static_cast<int>(r);
    out.value[o] = s[i];
    for (int j = 0; j < n; ++j) {  // rows of S L R_ref^T J_w etc. without (3, n) temporaries
      const Vector3d jw_r = R_ref_t_ * kin.J_w.col(j);
      const Vector3d jw_dot_r = R_ref_t_ * kin.J_w_dot.col(j);
      out.jac(o, j) = L.row(i).dot(jw_r);
      out.jac_dot(o, j) = L.row(i).dot(jw_dot_r) + L_dot.row(i).dot(jw_r);
    }
    out.rate[o] = 0.0;
    out.rate_dot[o] = 0.0;
  }
}

PlaneCoordinatesTask::PlaneCoordinatesTask(const RowMatrixX3d& basis_t) : basis_t_(basis_t) {}

void PlaneCoordinatesTask::evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const {
  const int k = rows();
  out.value.segment(row, k).noalias() = basis_t_ * kin.x;
  out.jac.middleRows(row, k).noalias() = basis_t_ * kin.J;
  out.rate.segment(row, k).setZero();
  out.jac_dot.middleRows(row, k).noalias() = basis_t_ * kin.J_dot;
  out.rate_dot.segment(row, k).setZero();
}

JointCoordinatesTask::JointCoordinatesTask(const std::vector<int>& indices, int n_joints)
    : indices_(indices), n_joints_(n_joints) {
  for (int i : indices_)
    if (i < 0 || i >= n_joints) throw std::invalid_argument("JointCoordinatesTask: index out of range");
}

void JointCoordinatesTask::evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const {
  const int k = rows();
  out.jac.middleRows(row, k).setZero();
  out.jac_dot.middleRows(row, k).setZero();
  for (int r = 0; r < k; ++r) {
    out.value[row + r] = kin.theta[indices_[r]];
    out.jac(row + r, indices_[r]) = 1.0;
  }
  out.rate.segment(row, k).setZero();
  out.rate_dot.segment(row, k).setZero();
}

void MapSet::add(std::shared_ptr<const PointMap> map) {
  rows_ += map->rows();
  maps_.push_back(std::move(map));
}

void MapSet::evaluate(const Kinematics& kin, double t_s, MapTerms& out) const {
  int row = 0;
  for (const auto& map : maps_) {
    map->evaluate(kin, t_s, row, out);
    row += map->rows();
  }
}

}  // namespace fjk
