// Kinematics (kinematics.hpp): the Pinocchio algorithms the parts call, on one model and data.
#include "kinematics_impl.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace hfcore {

namespace {
constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;
}

Kinematics::Kinematics(std::unique_ptr<KinematicsImpl> impl) : impl_(std::move(impl)) {}
Kinematics::~Kinematics() = default;

std::shared_ptr<Kinematics> Kinematics::copy() const {
  return std::make_shared<Kinematics>(std::make_unique<KinematicsImpl>(impl_->model));
}

int Kinematics::nv() const { return impl_->model.nv; }
int Kinematics::nq() const { return impl_->model.nq; }
int Kinematics::njoints() const { return impl_->model.njoints; }

int Kinematics::frame_id(const std::string& name) const {
  const auto& model = impl_->model;
  if (!model.existFrame(name)) return -1;
  return int(model.getFrameId(name));
}

void Kinematics::scale_gravity(double factor) {
  auto& g = impl_->model.gravity;
  g.linear(factor * g.linear());
  g.angular(factor * g.angular());
}

void Kinematics::configure(const Vec& q, const Vec* dq, bool frames) {
  // Configuration._compute
  auto& [model, data] = *impl_;
  jacobian_fid_ = -1;
  if (dq == nullptr)
    pinocchio::computeJointJacobians(model, data, q);
  else
    pinocchio::computeJointJacobiansTimeVariation(model, data, q, *dq);
  if (frames) pinocchio::updateFramePlacements(model, data);
}

Mat6x Kinematics::frame_jacobian(int fid) {
  Mat6x J;
  frame_jacobian(fid, J);
  return J;
}

void Kinematics::frame_jacobian(int fid, Mat6x& J) {
  J.setZero(6, impl_->model.nv);
  pinocchio::getFrameJacobian(impl_->model, impl_->data, fid, LWA, J);
}

Mat6x Kinematics::frame_jacobian_dot(int fid) {
  Mat6x J;
  frame_jacobian_dot(fid, J);
  return J;
}

void Kinematics::frame_jacobian_dot(int fid, Mat6x& J) {
  J.setZero(6, impl_->model.nv);
  pinocchio::getFrameJacobianTimeVariation(impl_->model, impl_->data, fid, LWA, J);
}

const Mat6x& Kinematics::frame_jacobian_ref(int fid) {
  if (fid != jacobian_fid_) {  // else the same frame at the same configuration: the same J
    jacobian_.setZero(6, impl_->model.nv);
    pinocchio::getFrameJacobian(impl_->model, impl_->data, fid, LWA, jacobian_);
    jacobian_fid_ = fid;
  }
  return jacobian_;
}

Vec3 Kinematics::frame_translation(int fid) const { return impl_->data.oMf[fid].translation(); }

Eigen::Matrix3d Kinematics::frame_rotation(int fid) const {
  return impl_->data.oMf[fid].rotation();
}

void Kinematics::compute_frame_jacobian(const Vec& q, int fid, Mat6x& J) {
  J.setZero(6, impl_->model.nv);
  pinocchio::computeFrameJacobian(impl_->model, impl_->data, q, fid, LWA, J);
  jacobian_fid_ = -1;  // the joint data now hold q's kinematics, not the last configure's
}

const Mat& Kinematics::crba(const Vec& q) {
  pinocchio::crba(impl_->model, impl_->data, q);  // fills the upper triangle
  return impl_->data.M;
}

Mat Kinematics::mass_matrix(const Vec& q) {
  Mat M = crba(q);
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  return M;
}

const Vec& Kinematics::nonlinear_effects(const Vec& q, const Vec& dq) {
  return pinocchio::nonLinearEffects(impl_->model, impl_->data, q, dq);
}

const Vec& Kinematics::gravity(const Vec& q) {
  return pinocchio::computeGeneralizedGravity(impl_->model, impl_->data, q);
}

const Mat& Kinematics::torque_regressor(const Vec& q, const Vec& v, const Vec& a) {
  return pinocchio::computeJointTorqueRegressor(impl_->model, impl_->data, q, v, a);
}

}  // namespace hfcore
