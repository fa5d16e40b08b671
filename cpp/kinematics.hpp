// Kinematics (core.hpp) and its Pinocchio data: included by core.cpp and model.cpp only.
#pragma once

#include <pinocchio/multibody.hpp>

#include "core.hpp"

namespace hfcore {

struct Kinematics {
  pinocchio::Model model;
  pinocchio::Data data;
  explicit Kinematics(const pinocchio::Model& m) : model(m), data(m) {}
  // Configuration._compute: joint Jacobians (and their rates when dq is given), frame placements.
  void configure(const Vec& q, const Vec* dq);
  Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jacobian(int fid);      // LOCAL_WORLD_ALIGNED
  Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jacobian_dot(int fid);  // LOCAL_WORLD_ALIGNED
  void frame_jacobian(int fid, Mat6x& J);      // the same into J (sized 6 × nv once)
  void frame_jacobian_dot(int fid, Mat6x& J);
};

}  // namespace hfcore
