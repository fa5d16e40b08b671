// Kinematics: one robot model and its Pinocchio data (Model/Data), behind a small facade. Only
// kinematics.cpp, model.cpp, regressor_products.cpp (the law's recursion over the bodies) and
// floor.cpp include Pinocchio; the parts call the algorithms through it.
#pragma once

#include "common.hpp"

namespace hfcore {

struct KinematicsImpl;  // pinocchio::Model and pinocchio::Data (kinematics.cpp)

class Kinematics {
 public:
  explicit Kinematics(std::unique_ptr<KinematicsImpl> impl);
  ~Kinematics();
  std::shared_ptr<Kinematics> copy() const;  // the same model, fresh data
  int nv() const;
  int nq() const;
  int njoints() const;
  int frame_id(const std::string& name) const;  // -1 when the model has no such frame
  void scale_gravity(double factor);            // model.gravity *= factor
  // Configuration._compute: joint Jacobians (and their rates when dq is given), frame
  // placements (all of them when ``frames``; the hot path passes false: getFrameJacobian and
  // getFrameJacobianTimeVariation set oMf of the frame they are asked, and those are the only
  // frames it reads)
  void configure(const Vec& q, const Vec* dq, bool frames = true);
  // configure(q, &dq, false) and, from the same pass over the joints, M(q) (its upper
  // triangle) and C q̇ + g: what computeJointJacobiansTimeVariation, crba and nonLinearEffects
  // compute one after the other, with the placements, velocities and Jacobians shared (crba
  // in the WORLD convention, M = Σ Jᵢᵀ Y_i^c Jᵢ over the subtrees); read by mass_upper() and
  // nle() (a model with mimic joints: the three algorithms)
  void configure_dynamics(const Vec& q, const Vec& dq);
  const Mat& mass_upper() const;  // M of the last configure_dynamics, its upper triangle
  const Vec& nle() const;         // C q̇ + g of the last configure_dynamics
  Mat6x frame_jacobian(int fid);      // LOCAL_WORLD_ALIGNED
  void frame_jacobian(int fid, Mat6x& J);  // the same into J (and oMf[fid])
  Mat6x frame_jacobian_dot(int fid);  // LOCAL_WORLD_ALIGNED
  void frame_jacobian_dot(int fid, Mat6x& J);
  const Mat6x& frame_jacobian_ref(int fid);  // J, memoised per configure (the frame cache)
  Vec3 frame_translation(int fid) const;     // oMf[fid] of the last configure / jacobian
  Eigen::Matrix3d frame_rotation(int fid) const;
  // computeFrameJacobian at q into J (and oMf[fid]): FrameConstraint.residual's one call
  void compute_frame_jacobian(const Vec& q, int fid, Mat6x& J);
  const Mat& crba(const Vec& q);  // M(q), its upper triangle (pinocchio::crba)
  Mat mass_matrix(const Vec& q);  // M(q), symmetric
  const Vec& nonlinear_effects(const Vec& q, const Vec& dq);  // C q̇ + g
  const Vec& gravity(const Vec& q);                           // g(q)
  const Mat& torque_regressor(const Vec& q, const Vec& v, const Vec& a);  // RNEA regressor
  KinematicsImpl& impl() { return *impl_; }  // its Pinocchio model and data (floor.cpp)

 private:
  std::unique_ptr<KinematicsImpl> impl_;
  int jacobian_fid_ = -1;  // the frame whose Jacobian ``jacobian_`` holds (-1: none)
  Mat6x jacobian_;
};

// A Kinematics of the model Python serialised (robot.model.saveToString(): locked joints and
// perturbed links come along); model.cpp
std::shared_ptr<Kinematics> make_kinematics(const std::string& model_text);
const char* pinocchio_version();  // PINOCCHIO_VERSION of the headers compiled against

// M (symmetric), g, C q̇ + g, a frame's placement, J and J̇ (the model agreement test's probe;
// ``one_pass``: M, C q̇ + g, J and J̇ from configure_dynamics, else from the separate algorithms)
struct Probe {
  Mat M, J, J_dot;
  Vec g, nle;
  Vec3 translation;
  Eigen::Matrix3d rotation;
  int nq = 0;
};
Probe probe(const std::string& model_text, const Vec& q, const Vec& dq, int fid,
            bool one_pass = false);

}  // namespace hfcore
