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

Probe probe(const std::string& model_text, const Vec& q, const Vec& dq, int fid,
            bool one_pass) {
  auto kin = make_kinematics(model_text);
  Probe out;
  out.g = kin->gravity(q);
  if (one_pass) {
    kin->configure_dynamics(q, dq);
    out.M = kin->mass_upper();
    out.M.triangularView<Eigen::StrictlyLower>() =
        out.M.transpose().triangularView<Eigen::StrictlyLower>();
    out.nle = kin->nle();
  } else {
    out.M = kin->mass_matrix(q);
    out.nle = kin->nonlinear_effects(q, dq);
    kin->configure(q, &dq);
  }
  out.J = kin->frame_jacobian(fid);  // (and oMf[fid], which configure_dynamics leaves)
  out.J_dot = kin->frame_jacobian_dot(fid);
  out.translation = kin->frame_translation(fid);
  out.rotation = kin->frame_rotation(fid);
  out.nq = kin->nq();
  return out;
}

}  // namespace hfcore
