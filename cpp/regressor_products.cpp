// RegressorProducts (regressor_products.hpp): robot/regressor_product.py's recursion in one
// sweep. With p_i, m_i the spatial velocities of body i for (q̇ ± u)/2 (in its frame):
//
//   a_i = ⁱXλ a_λ + S_i u̇_i + p_i × S_i (q̇_i + u_i)/2 − m_i × S_i (q̇_i − u_i)/2,  a_0 = −g
//   Φ_i = Φ(p_i, a_i) − Φ(m_i, 0)         (Φ_i π_i = I_i a_i + ½(v_i ×* I_i w_i + w_i ×* I_i v_i))
//   (Yᵀ w)_i = Φ_iᵀ σ_i,  σ_i = ⁱXλ σ_λ + S_i w_i;   Y π = Σ_i J_iᵀ Φ_i π_i (RNEA's backward sweep)
//
// Φ(v, a) is Pinocchio's bodyRegressor (Φ(v, a) π = I a + v ×* I v). The joints are those
// with one velocity and a constant motion subspace S_i (no bias c_J): then the symmetrised
// bias of the joint is p_i × S_i p̄_i − m_i × S_i m̄_i, and S_i is the velocity of body i for a
// unit velocity of joint i alone (read once, at construction).
#include "regressor_products.hpp"

#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/regressor.hpp>

#include <set>

#include "kinematics_impl.hpp"

namespace hfcore {

namespace {

using pinocchio::Force;
using pinocchio::Motion;
using pinocchio::SE3;
using BodyRegressor = Eigen::Matrix<double, 6, 10>;
template <class T>
using Aligned = pinocchio::container::aligned_vector<T>;

//: Pinocchio's joints of one velocity with a constant motion subspace (revolute, prismatic).
const std::set<std::string>& supported_joints() {
  static const std::set<std::string> names = {
      "JointModelRX",  "JointModelRY",  "JointModelRZ",  "JointModelRevoluteUnaligned",
      "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
      "JointModelRevoluteUnboundedUnaligned",
      "JointModelPX",  "JointModelPY",  "JointModelPZ",  "JointModelPrismaticUnaligned"};
  return names;
}

}  // namespace

struct RegressorProductsImpl {
  pinocchio::Model model;
  pinocchio::Data data;       // forwardKinematics(q): the placements liMi
  Aligned<Motion> S;          // S_i in body i's frame
  std::vector<int> v_index;   // idx_v of joint i
  Motion minus_g;             // a_0 = −g
  // the sweep's workspace (the Data side: sized once, σ's when the columns of W change)
  Aligned<Motion> p, m, a, sigma;
  Aligned<Force> f;
  Aligned<BodyRegressor> phi;
  BodyRegressor scratch;
  explicit RegressorProductsImpl(const pinocchio::Model& m_)
      : model(m_), data(m_), S(m_.njoints, Motion::Zero()), v_index(m_.njoints, 0),
        minus_g(-m_.gravity), p(m_.njoints), m(m_.njoints), a(m_.njoints),
        f(m_.njoints), phi(m_.njoints) {}
};

std::string RegressorProducts::unsupported(Kinematics& kin) {
  const auto& model = kin.impl().model;
  for (int j = 1; j < model.njoints; ++j) {
    const std::string name = model.joints[j].shortname();
    if (model.joints[j].nv() != 1 || supported_joints().count(name) == 0)
      return "the joint '" + model.names[j] + "' (" + name +
             "): the recursion takes revolute and prismatic joints";
  }
  return "";
}

bool RegressorProducts::same_model(Kinematics& a, Kinematics& b) {
  return a.impl().model == b.impl().model;
}

RegressorProducts::RegressorProducts(Kinematics& kin) {
  const std::string why = unsupported(kin);
  if (!why.empty()) throw std::invalid_argument("no recursive regressor products for " + why);
  impl_ = std::make_unique<RegressorProductsImpl>(kin.impl().model);
  const pinocchio::Model& model = impl_->model;
  pinocchio::Data& data = impl_->data;
  Aligned<Motion>& S = impl_->S;
  std::vector<int>& v_index = impl_->v_index;
  const Vec q0 = pinocchio::neutral(model);
  Vec unit = Vec::Zero(model.nv);
  for (int j = 1; j < model.njoints; ++j) {
    v_index[j] = int(model.joints[j].idx_v());
    unit.setZero();
    unit[v_index[j]] = 1.0;
    pinocchio::forwardKinematics(model, data, pin_arg(q0), pin_arg(unit));  // body j's velocity: S_j
    S[j] = data.v[j];
  }
}

RegressorProducts::~RegressorProducts() = default;

void RegressorProducts::operator()(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                                   const Eigen::Ref<const Vec>& pi, const Mat& W, Vec& y,
                                   Eigen::Ref<Mat> YtW, Kinematics* placed) const {
  RegressorProductsImpl& w = *impl_;
  const pinocchio::Model& model = w.model;
  if (placed == nullptr) pinocchio::forwardKinematics(model, w.data, pin_arg(q));
  const auto& liMi = placed == nullptr ? w.data.liMi : placed->impl().data.liMi;
  const int nj = model.njoints, k = int(W.cols());
  if (int(w.sigma.size()) != nj * k) w.sigma.assign(size_t(nj) * k, Motion::Zero());
  w.p[0].setZero(), w.m[0].setZero(), w.a[0] = w.minus_g;
  for (int c = 0; c < k; ++c) w.sigma[c].setZero();  // σ_0 = 0 (row 0 of each column block)
  for (int i = 1; i < nj; ++i) {  // the forward sweep: p, m, a, σ, Φ
    const SE3& X = liMi[i];
    const int parent = int(model.parents[i]), j = w.v_index[i];
    const Motion& S = w.S[i];
    const double hp = 0.5 * (dq[j] + u[j]), hm = dq[j] - hp;  // (q̇ ± u)/2 of joint i
    const Motion Sp = S * hp, Sm = S * hm;
    w.p[i] = X.actInv(w.p[parent]) + Sp;
    w.m[i] = X.actInv(w.m[parent]) + Sm;
    w.a[i] = X.actInv(w.a[parent]) + S * du[j] + (w.p[i].cross(Sp) - w.m[i].cross(Sm));
    pinocchio::bodyRegressor(w.p[i], w.a[i], w.phi[i]);
    pinocchio::bodyRegressor(w.m[i], Motion::Zero(), w.scratch);
    w.phi[i] -= w.scratch;
    const auto Phi_t = w.phi[i].transpose();
    for (int c = 0; c < k; ++c) {
      Motion& sigma = w.sigma[size_t(i) * k + c];
      sigma = X.actInv(w.sigma[size_t(parent) * k + c]) + S * W(j, c);
      YtW.block<10, 1>(10 * (i - 1), c).noalias() = Phi_t * sigma.toVector();
    }
    w.f[i] = Force(w.phi[i] * pi.segment<10>(10 * (i - 1)));
  }
  y.resize(model.nv);
  for (int i = nj - 1; i > 0; --i) {  // the backward sweep: τ_i = S_iᵀ f_i, f_λ += λXᵢ* f_i
    y[w.v_index[i]] = w.S[i].dot(w.f[i]);
    const int parent = int(model.parents[i]);
    if (parent > 0) w.f[parent] += liMi[i].act(w.f[i]);
  }
}

}  // namespace hfcore
