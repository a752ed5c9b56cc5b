// Shared types of the flexjoint kernels (plain Eigen: no Pinocchio in this header).
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace fjk {

using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using Matrix3Xd = Eigen::Matrix<double, 3, Eigen::Dynamic>;
using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// A read-only vector argument: a numpy array or an Eigen vector, without a copy.
using CRef = const Eigen::Ref<const VectorXd>&;

/// Times closer than this [s] are the same time (trajectory.TIME_TOLERANCE_S).
constexpr double kTimeToleranceS = 1e-9;

/// A singular or indefinite matrix in a small solve (numpy.linalg.LinAlgError on the Python side).
struct LinAlgError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// End-effector frame state and the joint state at one instant: what the maps read
/// (robot_model.PointKinematics).
struct Kinematics {
  Vector3d x = Vector3d::Zero();      // end point [m], world frame
  Vector3d x_dot = Vector3d::Zero();  // J theta_dot [m/s]
  Matrix3Xd J;                        // translational Jacobian (LOCAL_WORLD_ALIGNED) [m/rad]
  Matrix3Xd J_dot;                    // its time variation along theta_dot
  VectorXd theta;                     // joint state the kinematics were computed at [rad]
  VectorXd theta_dot;                 // [rad/s]
  Matrix3d R = Matrix3d::Identity();  // rotation of the end-effector frame in the world
  Matrix3Xd J_w;                      // angular Jacobian (world axes)
  Matrix3Xd J_w_dot;                  // its time variation

  explicit Kinematics(int n = 0)
      : J(Matrix3Xd::Zero(3, n)), J_dot(Matrix3Xd::Zero(3, n)), theta(VectorXd::Zero(n)),
        theta_dot(VectorXd::Zero(n)), J_w(Matrix3Xd::Zero(3, n)), J_w_dot(Matrix3Xd::Zero(3, n)) {}
};

/// Stacked terms of maps c(theta, t) (surfaces.MapTerms): c_dot = jac theta_dot + rate,
/// c_ddot = jac theta_dd + jac_dot theta_dot + rate_dot. Rows: constraint g first, then task y.
struct MapTerms {
  VectorXd value;
  MatrixXd jac;
  VectorXd rate;
  MatrixXd jac_dot;
  VectorXd rate_dot;

  MapTerms(int rows = 0, int n = 0)
      : value(VectorXd::Zero(rows)), jac(MatrixXd::Zero(rows, n)), rate(VectorXd::Zero(rows)),
        jac_dot(MatrixXd::Zero(rows, n)), rate_dot(VectorXd::Zero(rows)) {}
};

}  // namespace fjk
