// The expression kind's chain rule (constraints/expression.py; the module docstring there):
//   A = Σ_f g_f J_f + g_q,  ∂φ/∂t = g_t,  Ȧ = Σ_f (h_f J_f + g_f J̇_f) + h_q,
//   drift = hᵀ ż + Σ_f g_f J̇_f q̇,  ż = (J_y q̇, q̇, 1).
#include "kind_expression.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>

#include "kinematics.hpp"

namespace hfcore {

namespace {
constexpr auto LWA_FRAME = pinocchio::LOCAL_WORLD_ALIGNED;
using RowMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                              Eigen::RowMajor>>;
}  // namespace

void ExpressionKind::fill(Kinematics& kin, const Vec3& p, const Vec& q, double t,
                          bool with_rates) const {
  // ExpressionConstraint._fill (and the other frames' J_b, J̇_b: getFrameJacobian sets oMf)
  const int k = static_cast<int>(frame_ids.size());
  w.z.resize(size);
  w.z.segment<3>(0) = p;
  w.Jb.resize(k);
  if (with_rates) w.Jbd.resize(k);
  for (int j = 0; j < k; ++j) {
    const int fid = frame_ids[j];
    w.Jb[j].setZero(6, n);
    pinocchio::getFrameJacobian(kin.model, kin.data, fid, LWA_FRAME, w.Jb[j]);
    w.z.segment<3>(3 + 3 * j) = kin.data.oMf[fid].translation();
    if (with_rates) {
      w.Jbd[j].setZero(6, n);
      pinocchio::getFrameJacobianTimeVariation(kin.model, kin.data, fid, LWA_FRAME, w.Jbd[j]);
    }
  }
  w.z.segment(3 + 3 * k, n) = q;
  w.z[size - 1] = t;
}

void ExpressionKind::chain(const Mat& G, const Mat& Jp, Mat& A) const {
  // ExpressionConstraint._chain
  A.noalias() = G.leftCols(3) * Jp;
  const int k = static_cast<int>(frame_ids.size());
  for (int j = 0; j < k; ++j) A.noalias() += G.middleCols(3 + 3 * j, 3) * w.Jb[j].topRows<3>();
  if (uses_q) A += G.middleCols(3 + 3 * k, n);
}

void ExpressionKind::evaluate(Kinematics& kin, const Vec3& p, const Mat& Jp, const Mat* Jdp,
                              const Vec& q, const Vec* dq, double t, Values& v) const {
  const bool with_rates = Jdp != nullptr && dq != nullptr;
  fill(kin, p, q, t, with_rates);
  const int k = static_cast<int>(frame_ids.size());
  v.rates = with_rates;
  if (!with_rates) {
    w.out.resize(m + m * size);
    values(w.z.data(), theta.data(), w.out.data());
    w.G = RowMap(w.out.data() + m, m, size);
    v.phi = w.out.head(m);
    chain(w.G, Jp, v.A);
    v.phi_t = w.G.col(size - 1);
    return;
  }
  w.dz.resize(size);
  w.dz.segment<3>(0) = Jp * (*dq);
  for (int j = 0; j < k; ++j) w.dz.segment<3>(3 + 3 * j) = w.Jb[j].topRows<3>() * (*dq);
  w.dz.segment(3 + 3 * k, n) = *dq;
  w.dz[size - 1] = 1.0;
  w.out.resize(m + 2 * m * size);
  rates(w.z.data(), w.dz.data(), theta.data(), w.out.data());
  w.G = RowMap(w.out.data() + m, m, size);
  w.H = RowMap(w.out.data() + m + m * size, m, size);
  v.phi = w.out.head(m);
  chain(w.G, Jp, v.A);
  v.phi_t = w.G.col(size - 1);
  chain(w.H, Jp, v.A_dot);
  v.A_dot.noalias() += w.G.leftCols(3) * (*Jdp);
  Vec a = w.G.leftCols(3) * ((*Jdp) * (*dq));
  for (int j = 0; j < k; ++j) {
    const auto Gb = w.G.middleCols(3 + 3 * j, 3);
    v.A_dot.noalias() += Gb * w.Jbd[j].topRows<3>();
    a.noalias() += Gb * (w.Jbd[j].topRows<3>() * (*dq));
  }
  v.drift = w.H * w.dz + a;
}

void ExpressionKind::residual(Kinematics& kin, int frame_id, bool has_offset,
                              const Vec3& local_point, const Vec& q, double t, Vec& phi, Mat& A,
                              Vec& phi_t) const {
  // ExpressionConstraint.residual: one computeFrameJacobian without other frames, else the
  // joint Jacobians and every frame's
  w.Jf.setZero(6, n);
  if (frame_ids.empty()) {
    pinocchio::computeFrameJacobian(kin.model, kin.data, q, frame_id, LWA_FRAME, w.Jf);
  } else {
    pinocchio::computeJointJacobians(kin.model, kin.data, q);
    pinocchio::getFrameJacobian(kin.model, kin.data, frame_id, LWA_FRAME, w.Jf);
  }
  const auto& oMf = kin.data.oMf[frame_id];
  Vec3 p = oMf.translation();
  if (has_offset) {
    const Vec3 r = oMf.rotation() * local_point;
    p += r;
    // J_p = J_v − [r]× J_ω (geometry.py::point_transform B = [I  −[r]×], B J_f)
    Eigen::Matrix3d S;
    S << 0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0;
    w.Jp = w.Jf.topRows<3>() - S * w.Jf.bottomRows<3>();
  } else {
    w.Jp = w.Jf.topRows<3>();
  }
  Values v;
  evaluate(kin, p, w.Jp, nullptr, q, nullptr, t, v);
  phi = v.phi;
  A = v.A;
  phi_t = v.phi_t;
}

}  // namespace hfcore
