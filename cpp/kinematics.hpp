// Kinematics (core.hpp) and its Pinocchio data: included by core.cpp and model.cpp only.
#pragma once

#include <pinocchio/multibody.hpp>

#include "core.hpp"

namespace hfcore {

struct Kinematics {
  pinocchio::Model model;
  pinocchio::Data data;
  explicit Kinematics(const pinocchio::Model& m) : model(m), data(m) {}
  // Configuration._compute: joint Jacobians (and their rates when dq is given), frame placements
  // (all of them when ``frames``; the hot path passes false: getFrameJacobian and
  // getFrameJacobianTimeVariation set oMf of the frame they are asked, the same product
  // oMi[parent] * placement, and those are the only frames it reads).
  void configure(const Vec& q, const Vec* dq, bool frames = true);
  Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jacobian(int fid);      // LOCAL_WORLD_ALIGNED
  Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jacobian_dot(int fid);  // LOCAL_WORLD_ALIGNED
  void frame_jacobian(int fid, Mat6x& J);      // the same into J (sized 6 × nv once)
  void frame_jacobian_dot(int fid, Mat6x& J);
  const Mat6x& frame_jacobian_ref(int fid);    // J, memoised per configure (the frame cache)
  int jacobian_fid = -1;  // the frame whose Jacobian ``jacobian`` holds (-1: none)
  Mat6x jacobian;
};

}  // namespace hfcore
