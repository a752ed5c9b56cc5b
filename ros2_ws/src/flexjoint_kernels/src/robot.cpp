// The only translation unit that includes Pinocchio (it dominates compile time).
#include "robot.hpp"

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/rnea.hpp"

namespace fjk {

namespace pin = pinocchio;

struct Robot::Impl {
  pin::Model model;
  pin::Data data;
  pin::FrameIndex frame_id;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6, J6_dot;

  explicit Impl(const pin::Model& m, pin::FrameIndex fid)
      : model(m), data(m), frame_id(fid), J6(Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, m.nv)),
        J6_dot(Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, m.nv)) {}
};

namespace {

pin::SE3 se3(const Matrix4d& T) { return pin::SE3(Matrix3d(T.topLeftCorner<3, 3>()), Vector3d(T.topRightCorner<3, 1>())); }

pin::Model build_model(const RobotSpec& spec, pin::FrameIndex& frame_id) {
  pin::Model model;
  const int nj = static_cast<int>(spec.joints.size());
  for (int i = 0; i < nj; ++i) {
    const JointSpec& j = spec.joints[i];
    if (j.parent < 0 || j.parent > i) throw std::invalid_argument("robot: joint parents must precede their children");
    const std::string name = "joint" + std::to_string(i + 1);
    pin::JointIndex id;
    switch (j.kind) {
      case 0: id = model.addJoint(j.parent, pin::JointModelRX(), se3(j.placement), name); break;
      case 1: id = model.addJoint(j.parent, pin::JointModelRY(), se3(j.placement), name); break;
      case 2: id = model.addJoint(j.parent, pin::JointModelRZ(), se3(j.placement), name); break;
      case 3: id = model.addJoint(j.parent, pin::JointModelRevoluteUnaligned(j.axis), se3(j.placement), name); break;
      default: throw std::invalid_argument("robot: joint kind must be 0 (RX), 1 (RY), 2 (RZ) or 3 (unaligned)");
    }
    model.inertias[id] = pin::Inertia(j.mass_kg, j.lever_m, j.inertia_kg_m2);
  }
  for (int i = 0; i < nj; ++i) model.armature[i] = spec.joints[i].armature;
  if (spec.frame_parent < 0 || spec.frame_parent > nj) throw std::invalid_argument("robot: end point frame parent out of range");
  frame_id = model.addFrame(pin::Frame("end_point", static_cast<pin::JointIndex>(spec.frame_parent),
                                       se3(spec.frame_placement), pin::OP_FRAME));
  model.gravity = pin::Motion(spec.gravity_m_s2, Vector3d::Zero());
  return model;
}

}  // namespace

Robot::Robot(const RobotSpec& spec) : spec_(spec), n_(static_cast<int>(spec.joints.size())) {
  if (n_ < 1) throw std::invalid_argument("robot: at least one joint");
  for (const VectorXd* v : {&spec.K, &spec.D, &spec.I_r, &spec.D_r})
    if (v->size() != n_) throw std::invalid_argument("robot: K, D, I_r, D_r need one value per joint");
  pin::FrameIndex fid = 0;
  pin::Model model = build_model(spec, fid);
  impl_ = std::make_unique<Impl>(model, fid);
}

Robot::Robot(const Robot& other)
    : spec_(other.spec_), n_(other.n_), impl_(std::make_unique<Impl>(other.impl_->model, other.impl_->frame_id)) {}

Robot::~Robot() = default;

void Robot::mass_matrix(CRef theta, MatrixXd& M) {
  M = pin::crba(impl_->model, impl_->data, theta);
  for (int j = 0; j < n_; ++j)
    for (int i = j + 1; i < n_; ++i) M(i, j) = M(j, i);
}

void Robot::nonlinear_effects(CRef theta, CRef theta_dot, VectorXd& Q) {
  Q = pin::nonLinearEffects(impl_->model, impl_->data, theta, theta_dot);
}

void Robot::kinematics(CRef theta, CRef theta_dot, Kinematics& kin) {
  Impl& p = *impl_;
  pin::computeJointJacobiansTimeVariation(p.model, p.data, theta, theta_dot);
  pin::updateFramePlacement(p.model, p.data, p.frame_id);
  p.J6.setZero();
  p.J6_dot.setZero();
  pin::getFrameJacobian(p.model, p.data, p.frame_id, pin::LOCAL_WORLD_ALIGNED, p.J6);
  pin::getFrameJacobianTimeVariation(p.model, p.data, p.frame_id, pin::LOCAL_WORLD_ALIGNED, p.J6_dot);
  kin.J = p.J6.topRows<3>();
  kin.J_dot = p.J6_dot.topRows<3>();
  kin.J_w = p.J6.bottomRows<3>();
  kin.J_w_dot = p.J6_dot.bottomRows<3>();
  kin.R = p.data.oMf[p.frame_id].rotation();
  kin.x = p.data.oMf[p.frame_id].translation();
  kin.x_dot.noalias() = kin.J * theta_dot;
  kin.theta = theta;
  kin.theta_dot = theta_dot;
}

}  // namespace fjk
