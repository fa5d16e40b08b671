// The Pinocchio side of Kinematics (kinematics.hpp): included by kinematics.cpp, model.cpp and
// floor.cpp.
#pragma once

#include <pinocchio/multibody.hpp>

#include "kinematics.hpp"

// pinocchio/algorithm/regressor.hpp, declared only: its inline definition does not compile when
// instantiated here (Pinocchio 4.1, the universal joint); libpinocchio_default exports the
// explicit instantiation for VectorXd arguments, which this declaration links to.
namespace pinocchio {
template<typename Scalar, int Options, template<typename, int> class JointCollectionTpl,
         typename ConfigVectorType, typename TangentVectorType1, typename TangentVectorType2>
typename DataTpl<Scalar, Options, JointCollectionTpl>::MatrixXs& computeJointTorqueRegressor(
    const ModelTpl<Scalar, Options, JointCollectionTpl>& model,
    DataTpl<Scalar, Options, JointCollectionTpl>& data,
    const Eigen::MatrixBase<ConfigVectorType>& q, const Eigen::MatrixBase<TangentVectorType1>& v,
    const Eigen::MatrixBase<TangentVectorType2>& a);
}  // namespace pinocchio

namespace hfcore {

// A vector argument of Pinocchio's algorithms as the Eigen::Ref that libpinocchio_default's
// explicit instantiations take (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION declares them extern):
// a VectorXd deduces another template, which each unit would compile again (crba: ≈ 30 % of
// floor.cpp's compile time). Only for the algorithms the library holds for Ref arguments.
inline Eigen::Ref<const Vec> pin_arg(const Vec& v) { return v; }

struct KinematicsImpl {
  pinocchio::Model model;
  pinocchio::Data data;
  explicit KinematicsImpl(const pinocchio::Model& m) : model(m), data(m) {}
};

}  // namespace hfcore
