#include "maps.hpp"

#include <cmath>
#include <sstream>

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
  const double rho = std::sqrt(r.dot(r));
  if (!(rho > 1e-12 * radius_m_)) {
    std::ostringstream msg;
    msg << "SphereConstraint: end point at the centre [" << center_m_.transpose() << "]; the normal is undefined";
    throw std::invalid_argument(msg.str());
  }
  const Vector3d u = r / rho;
  const Vector3d u_dot = (kin.x_dot - u * u.dot(kin.x_dot)) / rho;
  out.value[row] = rho - radius_m_;
  out.jac.row(row).noalias() = u.transpose() * kin.J;
  out.rate[row] = 0.0;
  out.jac_dot.row(row).noalias() = u_dot.transpose() * kin.J;
  out.jac_dot.row(row).noalias() += u.transpose() * kin.J_dot;
  out.rate_dot[row] = 0.0;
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
