// Loading the model Python serialises, and the kinematics/dynamics probe of the agreement tests.
// (Boost serialisation is the heaviest header set: it gets a translation unit of its own.)
#include <pinocchio/serialization.hpp>

#include "kinematics_impl.hpp"

namespace hfcore {

std::shared_ptr<Kinematics> make_kinematics(const std::string& model_text) {
  pinocchio::Model model;
  model.loadFromString(model_text);
  return std::make_shared<Kinematics>(std::make_unique<KinematicsImpl>(model));
}

const char* pinocchio_version() { return PINOCCHIO_VERSION; }

Probe probe(const std::string& model_text, const Vec& q, const Vec& dq, int fid) {
  auto kin = make_kinematics(model_text);
  Probe out;
  out.M = kin->mass_matrix(q);
  out.g = kin->gravity(q);
  out.nle = kin->nonlinear_effects(q, dq);
  kin->configure(q, &dq);
  out.translation = kin->frame_translation(fid);
  out.rotation = kin->frame_rotation(fid);
  out.J = kin->frame_jacobian(fid);
  out.J_dot = kin->frame_jacobian_dot(fid);
  out.nq = kin->nq();
  return out;
}

}  // namespace hfcore
