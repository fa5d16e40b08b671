// The Pinocchio side of Kinematics (kinematics.hpp): included by kinematics.cpp and model.cpp.
#pragma once

#include <pinocchio/multibody.hpp>

#include "kinematics.hpp"

namespace hfcore {

struct KinematicsImpl {
  pinocchio::Model model;
  pinocchio::Data data;
  explicit KinematicsImpl(const pinocchio::Model& m) : model(m), data(m) {}
};

}  // namespace hfcore
