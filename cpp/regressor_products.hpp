// Y θ and Yᵀ W of Pinocchio's standard regressor without forming Y: one recursion over the
// bodies (robot/regressor_product.py::RegressorProducts, its inertial columns). The law part
// (law.cpp, Regressor::products) adds the friction and armature columns and the base columns.
#pragma once

#include "kinematics.hpp"

namespace hfcore {

struct RegressorProductsImpl;  // the Pinocchio model, data and the sweep's workspace

class RegressorProducts {
 public:
  // The recursion on ``model`` (its kinematics and gravity as they are now). Throws
  // std::invalid_argument naming a joint it does not take (unsupported(model) says which).
  explicit RegressorProducts(Kinematics& model);
  ~RegressorProducts();
  // "" when every joint is revolute or prismatic (Pinocchio's RX, RY, RZ, unaligned,
  // unbounded, PX, PY, PZ, unaligned: one velocity, a constant motion subspace), else a
  // sentence naming the first other joint
  static std::string unsupported(Kinematics& model);
  // whether a and b hold the same model (pinocchio::Model ==): their placements at a q agree
  static bool same_model(Kinematics& a, Kinematics& b);
  // y = Σ_i J_iᵀ Φ_i π_i (nv) and YtW = [Φ_iᵀ σ_i]_i (10 nb × k), σ_i = J_i W: the inertial
  // columns' Y π and Yᵀ W at (q, q̇, u, u̇), π (10 nb) the bodies' standard parameters.
  // ``placed``: a Kinematics of the same model already configured at q (its joint placements
  // are read, not computed again); null: forwardKinematics(q) here
  void operator()(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                  const Eigen::Ref<const Vec>& pi, const Mat& W, Vec& y, Eigen::Ref<Mat> YtW,
                  Kinematics* placed = nullptr) const;

 private:
  std::unique_ptr<RegressorProductsImpl> impl_;
};

}  // namespace hfcore
