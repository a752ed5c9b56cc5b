// Rigid link dynamics and end-point kinematics of a flexible-joint robot (robot_model.RobotModel in C++).
// The Pinocchio model is rebuilt from arrays extracted from the Python pinocchio.Model, so the controller's
// model (with its scaled masses) and the plant's are whatever the Python objects hold.
#pragma once

#include <memory>
#include <vector>

#include "types.hpp"

namespace fjk {

/// One 1-DoF revolute joint of the link side, in Pinocchio's terms.
struct JointSpec {
  int parent = 0;                             // parent joint index (0: the universe)
  int kind = 0;                               // 0 RX, 1 RY, 2 RZ, 3 revolute about `axis`
  Vector3d axis = Vector3d::UnitZ();          // unit axis (kind 3)
  Matrix4d placement = Matrix4d::Identity();  // joint placement in its parent joint's frame
  double mass_kg = 0.0;
  Vector3d lever_m = Vector3d::Zero();        // centre of mass in the joint frame [m]
  Matrix3d inertia_kg_m2 = Matrix3d::Zero();  // rotational inertia about the centre of mass
  double armature = 0.0;                      // pinocchio Model.armature entry
};

/// The whole robot: joints, end point frame, gravity and the flexibility diagonals of eqs (1)-(2).
struct RobotSpec {
  std::vector<JointSpec> joints;
  int frame_parent = 0;                             // the end point frame's parent joint
  Matrix4d frame_placement = Matrix4d::Identity();  // in that joint's frame
  Vector3d gravity_m_s2 = Vector3d(0.0, 0.0, -9.81);
  VectorXd K, D, I_r, D_r;  // stiffness, transmission damping, reflected rotor inertia and damping
};

class Robot {
 public:
  explicit Robot(const RobotSpec& spec);
  Robot(const Robot& other);  // own Pinocchio data
  Robot& operator=(const Robot&) = delete;
  ~Robot();

  int n() const { return n_; }
  const RobotSpec& spec() const { return spec_; }

  /// M(theta) (n, n) [kg m^2], symmetric (CRBA upper triangle mirrored), into M.
  void mass_matrix(CRef theta, MatrixXd& M);
  /// Q(theta, theta_dot) = C theta_dot + G(theta) [N m] (RNEA at zero acceleration), into Q.
  void nonlinear_effects(CRef theta, CRef theta_dot, VectorXd& Q);
  /// End point x, x_dot, J, J_dot (world frame) and the joint state, into kin.
  void kinematics(CRef theta, CRef theta_dot, Kinematics& kin);

 private:
  struct Impl;
  RobotSpec spec_;
  int n_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fjk
