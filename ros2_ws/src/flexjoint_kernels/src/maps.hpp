// Constraint surfaces g(x, t) = 0 (eq 3) and task coordinates y = h(x, t) (eq 5) of the end point:
// the C++ side of surfaces.py, with the same formulas.
//
// A MapSet is the ordered list of maps whose rows stack into [g; y]: the constraint's rows first, then the
// task's (a StackedTask is several task maps in a row). The controller and the plant only call
// MapSet::evaluate, so a new kind (a cylinder constraint, an orientation task) is one more PointMap
// subclass plus its binding, with no change to the steps.
#pragma once

#include <memory>
#include <vector>

#include "types.hpp"

namespace fjk {

class PointMap {
 public:
  virtual ~PointMap() = default;
  virtual int rows() const = 0;
  /// Rows [row, row + rows()) of out: c, jac, rate, jac_dot, rate_dot at the kinematics and time t_s [s].
  virtual void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const = 0;
};

/// n . x = offset + rate t (surfaces.PlaneConstraint): g = n.x - (d + d' t), E = n^T J, G = -d', E' = n^T J'.
class PlaneConstraint : public PointMap {
 public:
  PlaneConstraint(const Vector3d& normal, double offset_m, double offset_rate_m_s);
  int rows() const override { return 1; }
  void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const override;

 private:
  Vector3d normal_;
  double offset_m_, offset_rate_m_s_;
};

/// |x - c| = R (surfaces.SphereConstraint): g = rho - R, E = u^T J, E' = u'^T J + u^T J'.
class SphereConstraint : public PointMap {
 public:
  SphereConstraint(const Vector3d& center_m, double radius_m);
  int rows() const override { return 1; }
  void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const override;

 private:
  Vector3d center_m_;
  double radius_m_;
};

/// |(x - c) x a| = R (surfaces.CylinderConstraint): g = rho - R with q = (I - a a^T)(x - c), u = q / rho,
/// E = u^T J, E' = u'^T J + u^T J', u' = (I - u u^T) q' / rho.
class CylinderConstraint : public PointMap {
 public:
  CylinderConstraint(const Vector3d& center_m, const Vector3d& axis, double radius_m);
  int rows() const override { return 1; }
  void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const override;

 private:
  Vector3d center_m_, axis_;
  double radius_m_;
};

/// y = S s(R_ref^T R), s(E) = 1/2 vee(E - E^T) (orientation.OrientationTask): P = S L(E) R_ref^T J_w,
/// P' = S [L(E') R_ref^T J_w + L(E) R_ref^T J_w'], L(E) = 1/2 (tr(E) I - E), E' = [w_r]x E.
class OrientationTask : public PointMap {
 public:
  OrientationTask(const Matrix3d& reference_rotation, const std::vector<int>& rows);
  int rows() const override { return static_cast<int>(rows_.size()); }
  void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const override;

 private:
  Matrix3d R_ref_t_;
  std::vector<int> rows_;
};

/// y = basis^T x (surfaces.PlaneCoordinatesTask): P = basis^T J, P' = basis^T J'.
class PlaneCoordinatesTask : public PointMap {
 public:
  explicit PlaneCoordinatesTask(const RowMatrixX3d& basis_t);
  int rows() const override { return static_cast<int>(basis_t_.rows()); }
  void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const override;

 private:
  RowMatrixX3d basis_t_;
};

/// y = (theta_i, i in indices) (surfaces.JointCoordinatesTask): P = unit rows, P' = 0.
class JointCoordinatesTask : public PointMap {
 public:
  JointCoordinatesTask(const std::vector<int>& indices, int n_joints);
  int rows() const override { return static_cast<int>(indices_.size()); }
  void evaluate(const Kinematics& kin, double t_s, int row, MapTerms& out) const override;

 private:
  std::vector<int> indices_;
  int n_joints_;
};

class MapSet {
 public:
  void add(std::shared_ptr<const PointMap> map);
  int rows() const { return rows_; }
  /// All rows of the stacked maps at the kinematics and time t_s into out (out sized rows x n).
  void evaluate(const Kinematics& kin, double t_s, MapTerms& out) const;

 private:
  std::vector<std::shared_ptr<const PointMap>> maps_;
  int rows_ = 0;
};

}  // namespace fjk
