// Kinematics (kinematics.hpp): the Pinocchio algorithms the parts call, on one model and data.
#include "kinematics_impl.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace hfcore {

namespace {
constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;

using pinocchio::Data;
using pinocchio::JointIndex;
using pinocchio::Model;

// configure_dynamics' forward pass, per joint i: computeJointJacobiansTimeVariation's step
// (ᵒMᵢ, vᵢ, ᵒvᵢ, the columns Jᵢ = ᵒMᵢ Sᵢ and J̇ᵢ = ᵒvᵢ × Jᵢ), crba's in the WORLD convention
// (ᵒYᵢ = ᵒMᵢ Iᵢ) and nonLinearEffects' (a_gf,i = cᵢ + vᵢ × v_J + ⁱMₚ⁻¹ a_gf,p with
// a_gf,0 = −g, fᵢ = Iᵢ a_gf,i + vᵢ × Iᵢ vᵢ): the same expressions, one placement per joint
struct DynamicsForwardStep
    : pinocchio::fusion::JointUnaryVisitorBase<DynamicsForwardStep> {
  typedef boost::fusion::vector<const Model&, Data&, const Vec&, const Vec&> ArgsType;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel,
                   pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const Model& model, Data& data, const Vec& q, const Vec& v) {
    const JointIndex i = jmodel.id();
    const JointIndex parent = model.parents[i];
    jmodel.calc(jdata.derived(), q, v);
    data.liMi[i] = model.jointPlacements[i] * jdata.M();
    data.v[i] = jdata.v();
    if (parent > 0) {
      data.oMi[i] = data.oMi[parent] * data.liMi[i];
      data.v[i] += data.liMi[i].actInv(data.v[parent]);
    } else {
      data.oMi[i] = data.liMi[i];
    }
    auto J_cols = jmodel.jointCols(data.J);
    J_cols = data.oMi[i].act(jdata.S());
    data.ov[i] = data.oMi[i].act(data.v[i]);
    auto dJ_cols = jmodel.jointCols(data.dJ);
    pinocchio::motionSet::motionAction(data.ov[i], J_cols, dJ_cols);
    data.oYcrb[i] = data.oMi[i].act(model.inertias[i]);
    data.a_gf[i] = jdata.c() + (data.v[i] ^ jdata.v());
    data.a_gf[i] += data.liMi[i].actInv(data.a_gf[parent]);
    data.f[i] = model.inertias[i] * data.a_gf[i] + model.inertias[i].vxiv(data.v[i]);
  }
};

// its backward pass: crba's (WORLD: Fᵢ = ᵒY_i^c Jᵢ, M[i, subtree(i)] = Jᵢᵀ F_subtree,
// ᵒY_p^c += ᵒY_i^c) and nonLinearEffects' (nleᵢ = Sᵢᵀ fᵢ, f_p += ⁱMₚ fᵢ)
struct DynamicsBackwardStep
    : pinocchio::fusion::JointUnaryVisitorBase<DynamicsBackwardStep> {
  typedef boost::fusion::vector<const Model&, Data&> ArgsType;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel,
                   pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const Model& model, Data& data) {
    const JointIndex i = jmodel.id();
    const JointIndex parent = model.parents[i];
    auto Ag_cols = jmodel.jointCols(data.Ag);
    const auto J_cols = jmodel.jointCols(data.J);
    pinocchio::motionSet::inertiaAction(data.oYcrb[i], J_cols, Ag_cols);
    data.M.block(jmodel.idx_v(), jmodel.idx_v(), jmodel.nv(), data.nvSubtree[i]).noalias() =
        J_cols.transpose() * data.Ag.middleCols(jmodel.idx_v(), data.nvSubtree[i]);
    data.oYcrb[parent] += data.oYcrb[i];
    jmodel.jointVelocitySelector(data.nle) = jdata.S().transpose() * data.f[i];
    if (parent > 0) data.f[parent] += data.liMi[i].act(data.f[i]);
  }
};

// getFrameJacobian / getFrameJacobianTimeVariation in LOCAL_WORLD_ALIGNED for a model without
// mimic joints, as loops over the support of the frame's joint: oMf = oMᵢ · placement, p its
// origin, and per column j of the support J_f = [J_lin − p × J_ang; J_ang], J̇_f = [J̇_lin −
// p × J̇_ang − (v_lin + ω × p) × J_ang; J̇_ang] (v, ω: the joint's ᵒvᵢ); the same expressions
// as Pinocchio's, without its reference-frame switch and the other columns' zeroing
void frame_columns(const Model& model, Data& data, int fid, bool rate, Mat6x& out) {
  const pinocchio::Frame& frame = model.frames[fid];
  const JointIndex joint = frame.parentJoint;
  data.oMf[fid] = data.oMi[joint] * frame.placement;
  const Vec3 p = data.oMf[fid].translation();
  out.setZero(6, model.nv);
  if (joint == 0) return;
  const auto& jm = model.joints[joint];
  const Vec3 vp = rate ? Vec3(data.ov[joint].linear() + data.ov[joint].angular().cross(p))
                       : Vec3::Zero();
  for (Eigen::Index j = jm.idx_v() + jm.nv() - 1; j >= 0; j = data.parents_fromRow[size_t(j)]) {
    const auto src = rate ? data.dJ.col(j) : data.J.col(j);
    const Vec3 ang = src.tail<3>();
    Vec3 lin = src.head<3>() - p.cross(ang);
    if (rate) lin -= vp.cross(Vec3(data.J.col(j).tail<3>()));
    out.col(j).head<3>() = lin;
    out.col(j).tail<3>() = ang;
  }
}

}  // namespace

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
    pinocchio::computeJointJacobians(model, data, pin_arg(q));
  else
    pinocchio::computeJointJacobiansTimeVariation(model, data, pin_arg(q), pin_arg(*dq));
  if (frames) pinocchio::updateFramePlacements(model, data);
}

void Kinematics::configure_dynamics(const Vec& q, const Vec& dq) {
  auto& [model, data] = *impl_;
  jacobian_fid_ = -1;
  if (!model.mimicking_joints.empty()) {  // (the fused steps read no mimic joint)
    pinocchio::computeJointJacobiansTimeVariation(model, data, pin_arg(q), pin_arg(dq));
    pinocchio::crba(model, data, pin_arg(q));
    pinocchio::nonLinearEffects(model, data, pin_arg(q), pin_arg(dq));
    return;
  }
  if (q.size() != model.nq || dq.size() != model.nv)
    throw std::invalid_argument("configure_dynamics: q needs nq entries and dq nv");
  data.v[0].setZero();
  data.a_gf[0] = -model.gravity;
  data.oYcrb[0].setZero();
  for (JointIndex i = 1; i < JointIndex(model.njoints); ++i)
    DynamicsForwardStep::run(model.joints[i], data.joints[i],
                             DynamicsForwardStep::ArgsType(model, data, q, dq));
  for (JointIndex i = JointIndex(model.njoints - 1); i > 0; --i)
    DynamicsBackwardStep::run(model.joints[i], data.joints[i],
                              DynamicsBackwardStep::ArgsType(model, data));
  data.M.diagonal() += model.armature;  // (crba's last step)
}

const Mat& Kinematics::mass_upper() const { return impl_->data.M; }
const Vec& Kinematics::nle() const { return impl_->data.nle; }

Mat6x Kinematics::frame_jacobian(int fid) {
  Mat6x J;
  frame_jacobian(fid, J);
  return J;
}

void Kinematics::frame_jacobian(int fid, Mat6x& J) {
  auto& [model, data] = *impl_;
  if (model.mimicking_joints.empty()) return frame_columns(model, data, fid, false, J);
  J.setZero(6, model.nv);
  pinocchio::getFrameJacobian(model, data, fid, LWA, J);
}

Mat6x Kinematics::frame_jacobian_dot(int fid) {
  Mat6x J;
  frame_jacobian_dot(fid, J);
  return J;
}

void Kinematics::frame_jacobian_dot(int fid, Mat6x& J) {
  auto& [model, data] = *impl_;
  if (model.mimicking_joints.empty()) return frame_columns(model, data, fid, true, J);
  J.setZero(6, model.nv);
  pinocchio::getFrameJacobianTimeVariation(model, data, fid, LWA, J);
}

const Mat6x& Kinematics::frame_jacobian_ref(int fid) {
  if (fid != jacobian_fid_) {  // else the same frame at the same configuration: the same J
    frame_jacobian(fid, jacobian_);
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
  pinocchio::crba(impl_->model, impl_->data, pin_arg(q));  // fills the upper triangle
  return impl_->data.M;
}

Mat Kinematics::mass_matrix(const Vec& q) {
  Mat M = crba(q);
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  return M;
}

const Vec& Kinematics::nonlinear_effects(const Vec& q, const Vec& dq) {
  return pinocchio::nonLinearEffects(impl_->model, impl_->data, pin_arg(q), pin_arg(dq));
}

const Vec& Kinematics::gravity(const Vec& q) {
  return pinocchio::computeGeneralizedGravity(impl_->model, impl_->data, pin_arg(q));
}

const Mat& Kinematics::torque_regressor(const Vec& q, const Vec& v, const Vec& a) {
  return pinocchio::computeJointTorqueRegressor(impl_->model, impl_->data, q, v, a);
}

}  // namespace hfcore
