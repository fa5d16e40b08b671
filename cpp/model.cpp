// Loading the model Python serialises, and the kinematics/dynamics probe of the agreement tests.
// (Boost serialisation is the heaviest header set: it gets a translation unit of its own.)
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

#include "kinematics.hpp"

namespace hfcore {

std::shared_ptr<Kinematics> make_kinematics(const std::string& model_text) {
  // Python passes robot.model.saveToString(): locked joints and perturbed links come along
  pinocchio::Model model;
  model.loadFromString(model_text);
  return std::make_shared<Kinematics>(model);
}

const char* pinocchio_version() { return PINOCCHIO_VERSION; }

Probe probe(const std::string& model_text, const Vec& q, const Vec& dq, int fid) {
  auto kin = make_kinematics(model_text);
  Probe out;
  pinocchio::crba(kin->model, kin->data, q);
  out.M = kin->data.M;
  out.M.triangularView<Eigen::StrictlyLower>() =
      out.M.transpose().triangularView<Eigen::StrictlyLower>();
  out.g = pinocchio::computeGeneralizedGravity(kin->model, kin->data, q);
  out.nle = pinocchio::nonLinearEffects(kin->model, kin->data, q, dq);
  kin->configure(q, &dq);
  out.translation = kin->data.oMf[fid].translation();
  out.rotation = kin->data.oMf[fid].rotation();
  out.J = kin->frame_jacobian(fid);
  out.J_dot = kin->frame_jacobian_dot(fid);
  out.nq = kin->model.nq;
  return out;
}

}  // namespace hfcore
