// The kernels of holoforce's compiled core (see core.hpp). Each function names the Python
// function it mirrors; the arithmetic follows the Python expressions term by term so that the
// two paths agree to round-off (tests/test_core_kernels.py, tests/test_core_runs.py).
#include "kinematics.hpp"

#include <algorithm>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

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

namespace {

constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;
//: plant.py::_ONE_STEP
constexpr double ONE_STEP = 1e-10;

bool finite(const Vec& x) {  // closed_loop._finite
  return x.allFinite();
}

double max_abs(const Vec& x) {  // closed_loop._max_abs / plant._max_abs (NaN if an entry is NaN)
  double out = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double a = std::abs(x[i]);
    if (std::isnan(a)) return NaN;
    out = std::max(out, a);
  }
  return out;
}

double sign(double x) { return double(x > 0.0) - double(x < 0.0); }  // np.sign, sign(0) = 0

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string rounded(const Vec& q, int digits) {  // np.round(q, digits).tolist()
  std::ostringstream s;
  s << std::setprecision(15) << "[";
  const double scale = std::pow(10.0, digits);
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    if (i) s << ", ";
    s << std::nearbyint(q[i] * scale) / scale;
  }
  s << "]";
  return s.str();
}

Vec take(const Vec& x, const Idx& idx) {
  Vec out(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) out[i] = x[idx[i]];
  return out;
}

// state.py: a 3×3 skew matrix [r]× and geometry.py::point_transform B = [I  −[r]×]
Eigen::Matrix3d skew(const Vec3& r) {
  Eigen::Matrix3d S;
  S << 0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0;
  return S;
}

Eigen::Matrix<double, 3, 6> point_transform(const Vec3& r) {
  Eigen::Matrix<double, 3, 6> B;
  B.leftCols<3>().setIdentity();
  B.rightCols<3>() = -skew(r);
  return B;
}

// linalg.py::inverse_small (cofactors for m ≤ 3); returns false when A2 is exactly singular
bool inverse_small(const Mat& A2, Mat& inv) {
  const Eigen::Index m = A2.rows();
  inv.resize(m, m);
  if (m == 1) {
    if (A2(0, 0) == 0.0) return false;
    inv(0, 0) = 1.0 / A2(0, 0);
    return true;
  }
  if (m == 2) {
    const double a = A2(0, 0), b = A2(0, 1), c = A2(1, 0), d = A2(1, 1);
    const double det = a * d - b * c;
    if (det == 0.0) return false;
    inv << d / det, -b / det, -c / det, a / det;
    return true;
  }
  if (m == 3) {
    const double a = A2(0, 0), b = A2(0, 1), c = A2(0, 2), d = A2(1, 0), e = A2(1, 1),
                 f = A2(1, 2), g = A2(2, 0), h = A2(2, 1), i = A2(2, 2);
    const double c00 = e * i - f * h, c01 = f * g - d * i, c02 = d * h - e * g;
    const double det = a * c00 + b * c01 + c * c02;
    if (det == 0.0) return false;
    inv << c00, c * h - b * i, b * f - c * e, c01, a * i - c * g, c * d - a * f, c02,
        b * g - a * h, a * e - b * d;
    inv /= det;
    return true;
  }
  Eigen::FullPivLU<Mat> lu(A2);
  if (!lu.isInvertible()) return false;
  inv = lu.inverse();
  return true;
}

// linalg.py::sigma_max, sigma_min_square, condition
double sigma_max(const Mat& A) {
  if (A.rows() == 1) return std::sqrt(A.row(0).dot(A.row(0)));
  if (A.rows() == 2) {
    const Mat G = A * A.transpose();
    const double half = 0.5 * (G(0, 0) - G(1, 1));
    return std::sqrt(0.5 * (G(0, 0) + G(1, 1)) + std::sqrt(half * half + G(0, 1) * G(0, 1)));
  }
  return Eigen::JacobiSVD<Mat>(A).singularValues()[0];
}

double sigma_min_square(const Mat& A2) {
  if (A2.rows() == 1) return std::abs(A2(0, 0));
  if (A2.rows() == 2) {
    const double a = A2(0, 0), b = A2(0, 1), c = A2(1, 0), d = A2(1, 1);
    const double det = std::abs(a * d - b * c);
    const double T = a * a + b * b + c * c + d * d;
    const double smax = std::sqrt(0.5 * (T + std::sqrt(std::max(T * T - 4.0 * det * det, 0.0))));
    return smax > 0 ? det / smax : 0.0;
  }
  const Vec s = Eigen::JacobiSVD<Mat>(A2).singularValues();
  return s[s.size() - 1];
}

double condition(const Mat& A, const Mat& A2) {
  const double smin = sigma_min_square(A2);
  if (!(smin > 0.0)) return Inf;
  return sigma_max(A) / smin;
}

// plant.py::_solve_spd: S⁻¹ r for a small SPD S (a division, Cramer's rule, Cholesky)
Vec solve_spd(const Mat& S, const Vec& r) {
  const Eigen::Index m = S.rows();
  if (m == 1) return r / S(0, 0);
  if (m == 2) {
    const double a = S(0, 0), b = S(0, 1), c = S(1, 0), d = S(1, 1);
    const double det = a * d - b * c;
    if (det != 0.0) {
      Vec x(2);
      x << (d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det;
      return x;
    }
  }
  Eigen::LLT<Mat> llt(S);
  if (llt.info() == Eigen::Success) return llt.solve(r);
  Eigen::FullPivLU<Mat> lu(S);
  if (!lu.isInvertible()) throw CoreError("LinAlgError", "Singular matrix");
  return lu.solve(r);
}

double norm(const Vec& phi) {  // psi.py::_norm
  if (phi.size() == 1) return std::abs(phi[0]);
  double s = 0.0;
  for (Eigen::Index i = 0; i < phi.size(); ++i) s += phi[i] * phi[i];
  return std::sqrt(s);
}

}  // namespace

// --- signals ---------------------------------------------------------------------------------

void Signal::value(double t, Vec& x, Vec& dx, Vec& ddx) const {
  // Sinusoid.__call__ (one sine, one cosine), Constant (c, 0, 0), Sum (a + b, term by term)
  x = Vec::Zero(size);
  dx = Vec::Zero(size);
  ddx = Vec::Zero(size);
  bool first = true;
  for (const Term& term : terms) {
    Vec a(size), b(size), c(size);
    if (term.sinusoid) {
      for (int i = 0; i < size; ++i) {
        const double angle = term.omega[i] * t + term.phase[i];
        const double s = std::sin(angle);
        const double aw = term.amplitude[i] * term.omega[i];
        a[i] = term.offset[i] + term.amplitude[i] * s;
        b[i] = aw * std::cos(angle);
        c[i] = -(aw * term.omega[i]) * s;
      }
    } else {
      a = term.offset;
      b.setZero();
      c.setZero();
    }
    if (first) {
      x = a, dx = b, ddx = c;
      first = false;
    } else {
      x += a, dx += b, ddx += c;
    }
  }
}

Vec Signal::value(double t) const {
  Vec x, dx, ddx;
  value(t, x, dx, ddx);
  return x;
}

Vec Signal::first(double t) const {  // Sinusoid.first = (a ω) cos(ω t + φ)
  Vec x, dx, ddx;
  value(t, x, dx, ddx);
  return dx;
}

// --- kinematics ------------------------------------------------------------------------------

Constraint::Constraint() = default;
Constraint::~Constraint() = default;
Law::Law() = default;
Law::~Law() = default;
Plant::Plant() = default;
Plant::~Plant() = default;

std::shared_ptr<Kinematics> copy_kinematics(const Kinematics& kin) {
  return std::make_shared<Kinematics>(kin.model);
}

int kinematics_nv(const Kinematics& kin) { return kin.model.nv; }

void Kinematics::configure(const Vec& q, const Vec* dq) {  // Configuration._compute
  if (dq == nullptr)
    pinocchio::computeJointJacobians(model, data, q);
  else
    pinocchio::computeJointJacobiansTimeVariation(model, data, q, *dq);
  pinocchio::updateFramePlacements(model, data);
}

Eigen::Matrix<double, 6, Eigen::Dynamic> Kinematics::frame_jacobian(int fid) {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, model.nv);
  pinocchio::getFrameJacobian(model, data, fid, LWA, J);
  return J;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> Kinematics::frame_jacobian_dot(int fid) {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, model.nv);
  pinocchio::getFrameJacobianTimeVariation(model, data, fid, LWA, J);
  return J;
}

// --- the constraint ----------------------------------------------------------------------------

void Constraint::surface(const Vec3& p, double t, Vec& h, Mat& G, Vec& h_t) const {
  // PlaneConstraint._residual / _at: h = G p − (c + d(t)), G = nᵀ, ∂h/∂t = −ḋ
  G = normal.transpose();
  h.resize(1);
  h_t = Vec::Zero(1);
  if (!moving) {
    h[0] = normal.dot(p) - offset;
    return;
  }
  Vec d, dd, ddd;
  motion.value(t, d, dd, ddd);
  h[0] = normal.dot(p) - (offset + d[0]);
  h_t[0] = -dd[0];
}

bool Constraint::h_tt(double t, Vec& out) const {  // PlaneConstraint._h_tt: −d̈ (None at rest)
  if (!moving) return false;
  Vec d, dd, ddd;
  motion.value(t, d, dd, ddd);
  out = Vec::Constant(1, -ddd[0]);
  return true;
}

Values Constraint::evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t,
                            bool need_rates) const {
  // FrameConstraint.evaluate (and _point for an offset contact point), constant G
  (void)q;
  const bool rates = need_rates && dq != nullptr;
  const auto Jf = kin.frame_jacobian(frame_id);
  const Vec3 pf = kin.data.oMf[frame_id].translation();
  Vec3 p;
  Mat Jp, Jdp;
  if (!has_offset) {
    p = pf;
    Jp = Jf.topRows<3>();
    if (rates) Jdp = kin.frame_jacobian_dot(frame_id).topRows<3>();
  } else {
    const Vec3 r = kin.data.oMf[frame_id].rotation() * local_point;
    const auto B = point_transform(r);
    Jp = B * Jf;
    p = pf + r;
    if (rates) {
      const Vec3 rdot = B.rightCols<3>() * (Jf.bottomRows<3>() * (*dq));
      Jdp = B * kin.frame_jacobian_dot(frame_id) - skew(rdot) * Jf.bottomRows<3>();
    }
  }
  Values v;
  Mat G;
  surface(p, t, v.phi, G, v.phi_t);
  v.A = G * Jp;
  if (!rates) return v;
  v.rates = true;
  v.A_dot = G * Jdp;
  v.drift = v.A_dot * (*dq);
  Vec htt;
  if (h_tt(t, htt)) v.drift += htt;
  return v;
}

void Constraint::residual(const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const {
  // FrameConstraint.residual: one computeFrameJacobian, then (G B) J_f for an offset point
  Kinematics& kin = *residual_kin;
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jf = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, n);
  pinocchio::computeFrameJacobian(kin.model, kin.data, q, frame_id, LWA, Jf);
  const auto& oMf = kin.data.oMf[frame_id];
  Mat G;
  if (has_offset) {
    const Vec3 r = oMf.rotation() * local_point;
    surface(oMf.translation() + r, t, phi, G, phi_t);
    A = (G * point_transform(r)) * Jf;
    return;
  }
  surface(oMf.translation(), t, phi, G, phi_t);
  A = G * Jf.topRows<3>();
}

double Constraint::certified_step_squared(bool square) const {
  // ManifoldSolver._certified_step_squared
  const double L = curvature_bound;
  if (std::isnan(L) || !square) return -1.0;
  return L > 0 ? 0.2 * newton_tol / (std::sqrt(double(m)) * L) : Inf;
}

Constraint::Root Constraint::newton(Vec q, double t, const Idx& idx, const char* what,
                                    const Vec& where, Values* first) const {
  // ManifoldSolver._newton: Newton / Gauss–Newton on φ(q, t) = 0 in q[idx], backtracking
  Root root;
  Vec phi, phi_t;
  Mat A;
  residual(q, t, phi, A, phi_t);
  if (first != nullptr) {
    first->phi = phi;
    first->A = A;
    first->phi_t = phi_t;
  }
  int evaluations = 1;
  double err = norm(phi);
  const bool square = int(idx.size()) == m;
  const int single = (square && m == 1) ? idx[0] : -1;
  const double certified = certified_step_squared(square);
  for (int it = 0; it < newton_max_iter; ++it) {
    if (err <= newton_tol) break;
    // psi.py::_newton_step: −A2⁻¹ φ (square) or the least-norm −A2⁺ φ
    Vec step;
    double step1 = 0.0;
    bool ok;
    if (single >= 0) {
      const double a = A(0, single);
      step1 = a != 0.0 ? -phi[0] / a : Inf;
      ok = std::isfinite(step1);
    } else {
      Mat A2(m, idx.size());
      for (size_t j = 0; j < idx.size(); ++j) A2.col(j) = A.col(idx[j]);
      if (square) {
        Mat inv;
        ok = inverse_small(A2, inv);
        if (ok) step = -(inv * phi);
      } else {
        step = -A2.completeOrthogonalDecomposition().solve(phi);
        ok = true;
      }
      ok = ok && step.allFinite();
    }
    if (!ok)
      throw CoreError("SingularPartitionError",
                      name + ": A2 = ∂φ/∂q2 is singular during " + what + " at q = " +
                          rounded(q, 4) + ", t = " + fmt("%g", t) + "; choose another partition");
    const double step_sq = single >= 0 ? step1 * step1 : step.dot(step);
    if (step_sq <= certified) {
      if (single >= 0)
        q[single] += step1;
      else
        for (size_t j = 0; j < idx.size(); ++j) q[idx[j]] += step[j];
      root.q = q;
      root.A = A;
      root.phi_t = phi_t;
      root.phi_valid = false;
      return root;
    }
    double alpha = 1.0;
    Vec trial, phi_trial, phi_t_trial;
    Mat A_trial;
    double err_trial;
    while (true) {
      trial = q;
      if (single >= 0)
        trial[single] += alpha * step1;
      else
        for (size_t j = 0; j < idx.size(); ++j) trial[idx[j]] += alpha * step[j];
      residual(trial, t, phi_trial, A_trial, phi_t_trial);
      ++evaluations;
      err_trial = norm(phi_trial);
      if (err_trial < err || err_trial <= newton_tol) break;
      alpha *= 0.5;
      if (alpha < 1e-4) break;
    }
    if (!(err_trial < err) && !(err_trial <= newton_tol)) break;
    q = trial, phi = phi_trial, A = A_trial, phi_t = phi_t_trial, err = err_trial;
  }
  if (err <= std::max(newton_tol, 1e-10) && std::isfinite(err)) {
    root.q = q, root.phi = phi, root.A = A, root.phi_t = phi_t;
    return root;
  }
  throw CoreError("ProjectionError",
                  name + ": no solution for " + what + " at " + rounded(where, 6) + ", t = " +
                      fmt("%g", t) + ": ‖φ‖ = " + fmt("%.3g", err) + " after " +
                      std::to_string(evaluations) +
                      " evaluations (is the surface within reach from there?)");
}

void Constraint::psi_from_state(const Vec& q, double t, Vec& q_m, Values& at_q,
                                Values& at_q_m) const {
  // ManifoldSolver.psi_from_state (its warm-start memory is not used by the closed loop)
  Root root = newton(q, t, q2, "psi", q, &at_q);
  q_m = root.q;
  if (root.phi_valid) {
    at_q_m.phi = root.phi, at_q_m.A = root.A, at_q_m.phi_t = root.phi_t;
  } else {
    residual(q_m, t, at_q_m.phi, at_q_m.A, at_q_m.phi_t);
  }
}

Values Constraint::evaluate_at(const Vec& q, const Vec* dq, double t) const {
  Kinematics kin(residual_kin->model);
  kin.configure(q, dq);
  return evaluate(kin, q, dq, t, true);
}

VelocityMap Constraint::velocity_map(const Mat& A, const Vec& phi_t, const Vec& q) const {
  // state.py::velocity_map: J = E1 − E2 A2⁻¹ A1, v = −E2 A2⁻¹ ∂φ/∂t
  VelocityMap vm;
  const int n1 = n - m;
  vm.J = Mat::Zero(n, n1);
  for (int i = 0; i < n1; ++i) vm.J(q1[i], i) = 1.0;
  vm.v = Vec::Zero(n);
  const int k = single_q2();
  if (k >= 0) {
    const double a2 = A(0, k);
    const double cond = a2 != 0.0 ? std::sqrt(A.row(0).dot(A.row(0))) / std::abs(a2) : Inf;
    if (!(cond < max_condition))
      throw CoreError("SingularPartitionError",
                      name + ": A2 = ∂φ/∂q2 is ill-conditioned (condition number " +
                          fmt("%.3g", cond) + " ≥ " + fmt("%.3g", max_condition) + ") at q = " +
                          rounded(q, 4));
    const double inv = 1.0 / a2;
    for (int i = 0; i < n1; ++i) vm.J(k, i) = A(0, q1[i]) * -inv;
    vm.v[k] = -(inv * phi_t[0]);
    vm.inv = Mat::Constant(1, 1, inv);
    vm.cond = cond;
    return vm;
  }
  Mat A2(m, m), A1(m, n1);
  for (int j = 0; j < m; ++j) A2.col(j) = A.col(q2[j]);
  for (int j = 0; j < n1; ++j) A1.col(j) = A.col(q1[j]);
  Mat inv;
  const bool ok = inverse_small(A2, inv);
  const double cond = ok ? condition(A, A2) : Inf;
  if (!(cond < max_condition))
    throw CoreError("SingularPartitionError",
                    name + ": A2 = ∂φ/∂q2 is ill-conditioned (condition number " +
                        fmt("%.3g", cond) + " ≥ " + fmt("%.3g", max_condition) + ") at q = " +
                        rounded(q, 4));
  const Mat JA = -(inv * A1);
  const Vec vv = -(inv * phi_t);
  for (int j = 0; j < m; ++j) {
    vm.J.row(q2[j]) = JA.row(j);
    vm.v[q2[j]] = vv[j];
  }
  vm.inv = inv;
  vm.cond = cond;
  return vm;
}

Mat Constraint::velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J) const {
  // state.py::velocity_map_rate: J̇ = −E2 A2⁻¹ Ȧ J
  Mat Jd = Mat::Zero(J.rows(), J.cols());
  const int k = single_q2();
  if (k >= 0) {
    Jd.row(k) = (A_dot.row(0) * J) * -inv(0, 0);
    return Jd;
  }
  const Mat rows = -(inv * (A_dot * J));
  for (int j = 0; j < m; ++j) Jd.row(q2[j]) = rows.row(j);
  return Jd;
}

Vec Constraint::velocity_drift_rate(const Mat& inv, const Mat& A_dot, const Vec& v, const Vec& dq,
                                    const Vec& drift) const {
  // state.py::velocity_drift_rate: v̇ = −E2 A2⁻¹ (Ȧ (v − q̇) + drift)
  Vec vd = Vec::Zero(v.size());
  const int k = single_q2();
  if (k >= 0) {
    vd[k] = -(inv(0, 0) * (A_dot.row(0).dot(v - dq) + drift[0]));
    return vd;
  }
  const Vec rows = -(inv * (A_dot * (v - dq) + drift));
  for (int j = 0; j < m; ++j) vd[q2[j]] = rows[j];
  return vd;
}

// --- the law -----------------------------------------------------------------------------------

void Gain::set(const Mat& G) {  // GainOperator.__init__
  matrix = G;
  diagonal = G.diagonal();
  is_diagonal = (G - Mat(diagonal.asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
}

Vec Gain::operator()(const Vec& x) const {  // GainOperator.__call__
  if (is_diagonal) return diagonal.cwiseProduct(x);
  return matrix * x;
}

void Law::terms_at(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J,
                   Mat& Jd, Mat& A) const {
  // MotionForceController._terms_at (without v, v̇: the paper's law does not use them)
  const Constraint& c = *constraint;
  kin->configure(q, &dq);
  Values values = c.evaluate(*kin, q, &dq, t, true);
  VelocityMap own;
  if (known == nullptr) {
    own = c.velocity_map(values.A, values.phi_t, q);
    known = &own;
  }
  J = known->J;
  Jd = c.velocity_map_rate(known->inv, values.A_dot, known->J);
  A = values.A;
}

void Law::nominal_terms(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A) const {
  // MotionForceController.nominal_terms, for evaluate_at = "measured" (the q, q̇ of Y are
  // the measured ones; evaluate_at = "nominal_manifold" is not compiled)
  const Constraint& c = *constraint;
  if (jacobian_at_measured) {
    terms_at(q, dq, t, nullptr, J, Jd, A);
    return;
  }
  Vec q_m;
  Values at_q, at_q_m;
  try {
    c.psi_from_state(q, t, q_m, at_q, at_q_m);
  } catch (const CoreError& exc) {
    if (exc.kind != "ProjectionError" && exc.kind != "SingularPartitionError") throw;
    throw CoreError("ControlError",
                    "no q2 = ψ*(q1, t) on the nominal constraint '" + c.name +
                        "' for the measured q1 = " + rounded(take(q, c.q1), 6) + " at t = " +
                        fmt("%g", t) + " (needed for J*(q1)): " + exc.what());
  }
  const VelocityMap known = c.velocity_map(at_q_m.A, at_q_m.phi_t, q_m);
  const Vec dq_m = known.J * take(dq, c.q1) + known.v;
  terms_at(q_m, dq_m, t, &known, J, Jd, A);
  A = at_q.A;  // A* at the measured q
}

void Law::set_standard(const std::string& model_text, const std::string& fr, bool arm,
                       const Idx& cols) {
  regressor_kind = "standard";
  reg = make_kinematics(model_text);
  reg_2g = make_kinematics(model_text);
  reg_2g->model.gravity.linear(2.0 * reg->model.gravity.linear());
  reg_2g->model.gravity.angular(2.0 * reg->model.gravity.angular());
  friction = fr, armature = arm, columns = cols;
  const int nv = reg->model.nv;
  n_inertial = 10 * (reg->model.njoints - 1);
  const int n_fric = fr == "joint" ? nv : fr == "shared" ? 1 : 0;
  n_standard = n_inertial + 2 * n_fric + (arm ? nv : 0);
}

Mat Law::standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const {
  // parameters.py::StandardParameterization.regressor_unchecked: two RNEA regressors,
  // R_2g(q, (q̇+u)/2, u̇) − R_g(q, (q̇−u)/2, 0), then the friction and armature columns
  const int nv = reg->model.nv;
  Vec w1 = dq + u;
  w1 *= 0.5;
  Mat Y = Mat::Zero(nv, n_standard);
  Y.leftCols(n_inertial) =
      pinocchio::computeJointTorqueRegressor(reg_2g->model, reg_2g->data, q, w1, du);
  const Vec w2 = dq - w1, zero = Vec::Zero(nv);  // VectorXd: the exported instantiation
  Y.leftCols(n_inertial) -=
      pinocchio::computeJointTorqueRegressor(reg->model, reg->data, q, w2, zero);
  int col = n_inertial;
  if (friction == "joint") {
    for (int i = 0; i < nv; ++i) Y(i, col + i) = dq[i], Y(i, col + nv + i) = sign(dq[i]);
    col += 2 * nv;
  } else if (friction == "shared") {
    for (int i = 0; i < nv; ++i) Y(i, col) = dq[i], Y(i, col + 1) = sign(dq[i]);
    col += 2;
  }
  if (armature)
    for (int i = 0; i < nv; ++i) Y(i, col + i) = du[i];
  if (columns.empty()) return Y;
  Mat base(nv, columns.size());  // BaseParameterization.regressor_unchecked: Y[:, idx_1]
  for (size_t j = 0; j < columns.size(); ++j) base.col(j) = Y.col(columns[j]);
  return base;
}

Mat Law::regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const {
  if (regressor_kind == "standard") return standard_regressor(q, dq, u, du);
  // models/paper_two_link.py::PaperTwoLinkParameterization.regressor_unchecked
  const double q1 = q[0], q2 = q[1], dq1 = dq[0], dq2 = dq[1], u1 = u[0], u2 = u[1],
               du1 = du[0], du2 = du[1];
  const double k = kappa;
  const double c2 = std::cos(q2), s2 = std::sin(q2);
  const double gc1 = g * std::cos(q1), gc12 = g * std::cos(q1 + q2);
  Mat Y(2, 6);
  Y << k * du1, k * (2.0 * c2 * du1 + c2 * du2 - s2 * dq2 * u1 - s2 * (dq1 + dq2) * u2),
      k * (du2 + gc12), k * gc1, dq1, sign(dq1),  //
      0.0, k * (c2 * du1 + s2 * dq1 * u1), k * (du1 + du2 + gc12), 0.0, dq2, sign(dq2);
  return Y;
}

ControlOutput Law::compute(double t, const Vec& q, const Vec& dq, const Vec& x) const {
  // RobustAdaptiveController.compute: τ of (9) with v_a of (13), ρ of (10)
  if (computed_torque) return compute_computed_torque(t, q, dq, x);
  const Constraint& c = *constraint;
  ControlOutput out;
  out.t = t;
  Mat J, Jd, A;
  Vec q_m, dq_m;  // evaluate_at = "nominal_manifold": Y's (q, q̇) = (q_m, q̇_m) (NominalTerms.q)
  if (evaluate_at_measured)
    nominal_terms(q, dq, t, J, Jd, A);
  else
    nominal_terms_manifold(q, dq, t, J, Jd, A, q_m, dq_m);
  const Vec& q_e = evaluate_at_measured ? q : q_m;
  const Vec& dq_e = evaluate_at_measured ? dq : dq_m;
  out.theta_hat = x.head(r);
  out.e_f = x.segment(r, m);
  Vec ddq1d, lam_d_dot, lam_d_ddot;
  q1d.value(t, out.q1d, out.dq1d, ddq1d);  // law.py::_references
  out.lam_d = lambda_d.value(t);
  const Vec q1 = take(q_e, c.q1), dq1 = take(dq_e, c.q1);  // the measured q1 in both modes
  // errors.py::motion_errors
  out.e_m = out.q1d - q1;
  const Vec de_m = out.dq1d - dq1;
  const Vec q_a = Lm(out.e_m) + out.dq1d;
  const Vec dq_a = Lm(de_m) + ddq1d;
  out.s = q_a - dq1;
  const Vec u = J * q_a;
  const Vec du = Jd * q_a + J * dq_a;
  const Mat Y = regressor(q_e, dq_e, u, du);
  Vec force = out.lam_d + kf * out.e_f;
  if (force_extension != "none") extension_force(out, x, Y, A, force);  // + η
  if (m == 1)
    out.tau = Y * out.theta_hat - A.row(0).transpose() * force[0];
  else
    out.tau = Y * out.theta_hat - A.transpose() * force;
  Vec motion = K(out.s);
  if (use_robust) {
    double y2_sq = y2_fixed;
    if (std::isnan(y2_sq)) {  // robust.py::y2_norm_squared
      if (m == 1) {
        y2_sq = Y.row(c.q2[0]).dot(Y.row(c.q2[0]));
      } else {
        Mat rows(m, r);
        for (int j = 0; j < m; ++j) rows.row(j) = Y.row(c.q2[j]);
        const Mat G = rows * rows.transpose();
        if (m == 2) {
          const double a = G(0, 0), b = G(0, 1), cc = G(1, 1);
          y2_sq = 0.5 * (a + cc) + std::sqrt(0.25 * (a - cc) * (a - cc) + b * b);
        } else {
          y2_sq = Eigen::SelfAdjointEigenSolver<Mat>(G).eigenvalues().maxCoeff();
        }
      }
    }
    // robust.py::RobustTerm.__call__ (13)
    const double gain = coefficient * y2_sq + km * out.e_m.dot(out.e_m);
    out.v_a = two_Pm(out.e_m) + gain * out.s;
    motion = motion + out.v_a;
  } else {
    out.v_a = Vec::Zero(n1);
  }
  for (int i = 0; i < n1; ++i) out.tau[c.q1[i]] += motion[i];  // + E1 (K s + v_a)
  if (adapt) {
    out.rho = Gamma(Y.transpose() * (J * out.s));  // ρ = Γ Yᵀ J* s (10)
    out.has_rho = true;
  }
  if (!out.tau.allFinite()) {  // MotionForceController._check_tau
    std::ostringstream s;
    s << "RobustAdaptiveController: the torque is not finite at t = " << fmt("%g", t);
    throw CoreError("NonFiniteError", s.str());
  }
  return out;
}

Vec Law::project(const Vec& theta_hat, const Vec& rho) const {
  // projection.py::Projection.__call__ (11), Remark 2, none
  if (projection == "pomet_praly") {
    Vec out = rho;
    for (int i = 0; i < r; ++i) {
      const double th = theta_hat[i];
      const double sq = th * th;
      if (sq <= M2[i]) continue;
      const double ell = (sq - M2[i]) * inv_den[i];
      if (ell > 0.0 && th * rho[i] > 0.0) out[i] = (1.0 - ell) * rho[i];
    }
    return out;
  }
  if (projection == "simplified") {
    Vec out = rho;
    for (int i = 0; i < r; ++i)
      if (!(std::abs(theta_hat[i]) <= M[i])) out[i] = 0.0;
    return out;
  }
  return rho;
}

Vec Law::derivative(const ControlOutput& out, const Vec& lam) const {
  // RobustAdaptiveController.derivative: [Proj(θ̂, ρ) (10)–(11); λ̃ − (1 + γ²) Λf e_f (5)]
  if (!lam.allFinite())
    throw CoreError("NonFiniteError", "lambda for constraint '" + constraint->name +
                                          "' must be finite");
  if (computed_torque) return out.lam_d - lam;  // ComputedTorqueController.derivative: ż = λ̃
  const Vec lam_tilde = out.lam_d - lam;          // errors.py::force_error
  const Vec de_f = lam_tilde - filter(out.e_f);   // force_filter.py::force_filter_rate
  if (force_extension != "none") return extension_derivative(out, lam_tilde, de_f);
  Vec dx(r + m);
  dx.head(r) = out.has_rho ? project(out.theta_hat, out.rho) : Vec::Zero(r);
  dx.tail(m) = de_f;
  return dx;
}

// --- evaluate_at = "nominal_manifold" and the force extensions (control/force_extension.py) ----

namespace {

// projection.py::Projection.__call__, kind "pomet_praly" (11), with bounds M² and
// 1/(ε² + 2εM) given (the integral's anti-windup Proj_η: M = L, ε = L/10)
Vec pomet_praly(const Vec& theta, const Vec& rho, const Vec& M2, const Vec& inv_den) {
  Vec out = rho;
  for (int i = 0; i < theta.size(); ++i) {
    const double th = theta[i];
    const double sq = th * th;
    if (sq <= M2[i]) continue;
    const double ell = (sq - M2[i]) * inv_den[i];
    if (ell > 0.0 && th * rho[i] > 0.0) out[i] = (1.0 - ell) * rho[i];
  }
  return out;
}

// MotionForceController.nominal_terms: ψ*'s Newton solve from the measured q, its failure a
// ControlError naming the measured q1
void psi_for_law(const Constraint& c, const Vec& q, double t, Vec& q_m, Values& at_q,
                 Values& at_q_m) {
  try {
    c.psi_from_state(q, t, q_m, at_q, at_q_m);
  } catch (const CoreError& exc) {
    if (exc.kind != "ProjectionError" && exc.kind != "SingularPartitionError") throw;
    throw CoreError("ControlError",
                    "no q2 = ψ*(q1, t) on the nominal constraint '" + c.name +
                        "' for the measured q1 = " + rounded(take(q, c.q1), 6) + " at t = " +
                        fmt("%g", t) + " (needed for J*(q1)): " + exc.what());
  }
}

}  // namespace

int Law::state_size() const {
  // RobustAdaptiveController.state_size: r + m, + m (integral η), + r (normal θ̂_n);
  // ComputedTorqueController.state_size: m
  if (computed_torque) return m;
  if (force_extension == "integral") return r + 2 * m;
  if (force_extension == "normal_adaptive") return 2 * r + m;
  return r + m;
}

void Law::nominal_terms_manifold(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A,
                                 Vec& q_m, Vec& dq_m) const {
  // MotionForceController.nominal_terms, evaluate_at = "nominal_manifold": A* and Y's (q, q̇)
  // at (q_m, q̇_m); J*, J̇* at q_m (jacobian_at = "nominal_manifold") or at the measured q
  const Constraint& c = *constraint;
  Values at_q, at_q_m;
  psi_for_law(c, q, t, q_m, at_q, at_q_m);
  const VelocityMap known = c.velocity_map(at_q_m.A, at_q_m.phi_t, q_m);
  dq_m = known.J * take(dq, c.q1) + known.v;
  if (!jacobian_at_measured) {
    terms_at(q_m, dq_m, t, &known, J, Jd, A);  // A* = A*(q_m) of the same evaluation
    return;
  }
  terms_at(q, dq, t, nullptr, J, Jd, A);  // J* at the measured q
  A = at_q_m.A;                          // A* at q_m
}

Mat Law::normal_regressor(const Mat& Y, const Mat& A) const {
  // force_extension.py::normal_regressor: Y_n = A2*⁻ᵀ E2ᵀ Y (m×r), A2* = A* E2
  const Idx& q2 = constraint->q2;
  Mat A2t(m, m), rows(m, r);
  for (int j = 0; j < m; ++j) {
    rows.row(j) = Y.row(q2[j]);
    for (int i = 0; i < m; ++i) A2t(i, j) = A(j, q2[i]);
  }
  if (m == 1) return rows / A2t(0, 0);
  return A2t.partialPivLu().solve(rows);  // np.linalg.solve: LU with partial pivoting
}

Vec Law::composite_rate(const Mat& Y_n, const Vec& z) const {
  // force_extension.py::CompositeAdaptation.rate: ρ_c = −kc Γ Y_nᵀ z / (1 + ‖Y_n‖²_F)
  // (np.sum sums pairwise beyond 8 entries, here in order: the same to round-off)
  double sq = 0.0;
  for (int i = 0; i < Y_n.rows(); ++i)
    for (int j = 0; j < Y_n.cols(); ++j) sq += Y_n(i, j) * Y_n(i, j);
  const double norm = 1.0 + sq;
  return Gamma(Y_n.transpose() * z) * (-kc / norm);
}

void Law::extension_force(ControlOutput& out, const Vec& x, const Mat& Y, const Mat& A,
                          Vec& force) const {
  // RobustAdaptiveController.compute, the extension's terms: λd + kf e_f + η
  if (force_extension == "integral") {
    out.eta = x.segment(r + m, m);
    out.eta_signal = "force_integral";
    force = force + out.eta;  // the integral's normal force
  } else if (force_extension == "normal_adaptive") {
    out.eta_signal = "normal_feedforward";
    out.Y_n = normal_regressor(Y, A);
    out.theta_n = x.segment(r + m, r);
    out.eta = out.Y_n * (out.theta_hat - out.theta_n);  // NormalAdaptation.force
    force = force + out.eta;                            // the normal rows get Y_n θ̂_n
  } else if (force_extension == "composite" && adapt) {
    out.Y_n = normal_regressor(Y, A);  // for ρ_c in derivative (law.py: from cache Y, A*)
  }
}

Vec Law::extension_derivative(const ControlOutput& out, const Vec& lam_tilde,
                              const Vec& de_f) const {
  // RobustAdaptiveController.derivative with a force extension
  Vec dx(state_size());
  if (force_extension == "composite" && out.has_rho) {
    // ρ + ρ_c, z = λ̃ + kf e_f the normal prediction error
    const Vec rho = out.rho + composite_rate(out.Y_n, lam_tilde + kf * out.e_f);
    dx.head(r) = project(out.theta_hat, rho);
  } else {
    dx.head(r) = out.has_rho ? project(out.theta_hat, out.rho) : Vec::Zero(r);
  }
  dx.segment(r, m) = de_f;
  if (force_extension == "integral") {  // ForceIntegral.rate: η̇ = Proj_η(η, ki_f λ̃)
    dx.tail(m) = pomet_praly(out.eta, ki_f * lam_tilde, int_M2, int_inv_den);
  } else if (force_extension == "normal_adaptive") {
    // NormalAdaptation.rate: θ̂̇_n = Proj(θ̂_n, ρ_c(Y_n, z_n)), z_n = λ̃ + kf e_f
    const Vec z_n = lam_tilde + kf * out.e_f;
    dx.tail(r) = project(out.theta_n, composite_rate(out.Y_n, z_n));
  }
  return dx;
}

// --- controller.kind = "computed_torque" (control/baselines.py) --------------------------------

void Law::terms_at_v_dot(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J,
                         Mat& Jd, Mat& A, Vec& vd) const {
  // MotionForceController._terms_at with needs_v_dot: J, J̇, A and v̇ (velocity_drift_rate)
  const Constraint& c = *constraint;
  kin->configure(q, &dq);
  Values values = c.evaluate(*kin, q, &dq, t, true);
  VelocityMap own;
  if (known == nullptr) {
    own = c.velocity_map(values.A, values.phi_t, q);
    known = &own;
  }
  J = known->J;
  Jd = c.velocity_map_rate(known->inv, values.A_dot, known->J);
  vd = c.velocity_drift_rate(known->inv, values.A_dot, known->v, dq, values.drift);
  A = values.A;
}

void Law::nominal_terms_v_dot(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A,
                              Vec& vd, Vec& q_m, Vec& dq_m) const {
  // MotionForceController.nominal_terms for a law with needs_v_dot; (q_m, q̇_m) is set when
  // Y's (q, q̇) are on the nominal manifold (evaluate_at = "nominal_manifold")
  const Constraint& c = *constraint;
  if (jacobian_at_measured && evaluate_at_measured) {
    terms_at_v_dot(q, dq, t, nullptr, J, Jd, A, vd);
    return;
  }
  Vec qm;
  Values at_q, at_q_m;
  psi_for_law(c, q, t, qm, at_q, at_q_m);
  const VelocityMap known = c.velocity_map(at_q_m.A, at_q_m.phi_t, qm);
  const Vec dqm = known.J * take(dq, c.q1) + known.v;
  if (!evaluate_at_measured) {
    q_m = qm, dq_m = dqm;
    if (!jacobian_at_measured) {
      terms_at_v_dot(qm, dqm, t, &known, J, Jd, A, vd);
      return;
    }
    terms_at_v_dot(q, dq, t, nullptr, J, Jd, A, vd);  // J* at the measured q
    A = at_q_m.A;
    return;
  }
  terms_at_v_dot(qm, dqm, t, &known, J, Jd, A, vd);
  A = at_q.A;  // A* at the measured q
}

ControlOutput Law::compute_computed_torque(double t, const Vec& q, const Vec& dq,
                                           const Vec& x) const {
  // ComputedTorqueController.compute: τ = M*(J* a1 + J̇* q̇1 + v̇*) + h* − A*ᵀ(λd + ki z)
  const Constraint& c = *constraint;
  ControlOutput out;
  out.t = t;
  Mat J, Jd, A;
  Vec vd, q_m, dq_m;
  nominal_terms_v_dot(q, dq, t, J, Jd, A, vd, q_m, dq_m);
  const Vec& q_e = evaluate_at_measured ? q : q_m;
  const Vec& dq_e = evaluate_at_measured ? dq : dq_m;
  Vec ddq1d;
  q1d.value(t, out.q1d, out.dq1d, ddq1d);  // MotionForceController.references
  out.lam_d = lambda_d.value(t);
  const Vec q1 = take(q_e, c.q1), dq1 = take(dq_e, c.q1);
  // errors.py::motion_errors (e_m, ė_m, s)
  out.e_m = out.q1d - q1;
  const Vec de_m = out.dq1d - dq1;
  const Vec q_a = Lm(out.e_m) + out.dq1d;
  out.s = q_a - dq1;
  const Vec a1 = ddq1d + Kd(de_m) + Kp(out.e_m);
  const Vec a = J * a1 + Jd * dq1 + vd;  // desired q̈ on the constraint
  if (ct_regressor) {  // model "parameterization": M* a + h* = Y(q, q̇, q̇, a) θ̂(0)
    out.tau = regressor(q_e, dq_e, dq_e, a) * theta0;
  } else {  // Robot.mass_matrix (CRBA, the upper triangle mirrored) and Robot.bias (C q̇ + g)
    pinocchio::crba(robot->model, robot->data, q_e);
    Mat Mq = robot->data.M;
    Mq.triangularView<Eigen::StrictlyLower>() =
        Mq.transpose().triangularView<Eigen::StrictlyLower>();
    const Vec h = pinocchio::nonLinearEffects(robot->model, robot->data, q_e, dq_e);
    out.tau = Mq * a + h;
  }
  const Vec z = x.head(m);
  out.tau = out.tau - A.transpose() * (out.lam_d + ki * z);
  out.e_f = Vec::Zero(m);
  out.theta_hat = theta0;
  out.v_a = Vec::Zero(n1);
  out.eta = z;
  out.eta_signal = "lam_int";
  if (!out.tau.allFinite()) {  // MotionForceController._check_tau
    std::ostringstream s;
    s << "ComputedTorqueController: the torque is not finite at t = " << fmt("%g", t);
    throw CoreError("NonFiniteError", s.str());
  }
  return out;
}

// --- the plant ---------------------------------------------------------------------------------

Vec Plant::friction_torque(const Vec& dq) const {
  // friction.py::JointFriction.torque (model "sign")
  Vec f(n);
  std::vector<bool> stuck(n, false);
  for (int i : sticking(dq)) stuck[i] = true;
  for (int i = 0; i < n; ++i) {
    const double sg = stuck[i] ? 0.0 : sign(dq[i]);
    double fi = viscous[i] * dq[i];
    fi += coulomb[i] * sg;
    if (has_stribeck) {
      double e = std::abs(dq[i]);
      e *= neg_inv_vs[i];
      e = std::exp(e);
      e *= stribeck[i];
      e *= sg;
      fi += e;
    }
    f[i] = fi;
  }
  return f;
}

Idx Plant::sticking(const Vec& dq) const {
  // JointFriction.sticking: |q̇_i| < v_th with dry friction (stick_slip only)
  Idx out;
  if (!stick_slip) return out;
  for (int i = 0; i < n; ++i)
    if (std::abs(dq[i]) < stick_velocity && breakaway[i] > 0) out.push_back(i);
  return out;
}

Mat Plant::mass_matrix(const Vec& q) {  // TruePlant.mass_matrix: symmetric, scaled
  pinocchio::crba(dyn->model, dyn->data, q);
  Mat M = dyn->data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  if (u_mass != 0.0) M *= 1.0 + u_mass;
  return M;
}

namespace {

// stiction.py::solve_sticking: (q̈, λ) with the stuck joints' rows q̈_i = −2α q̇_i, releasing
// those whose stiction torque exceeds the break-away level
void solve_sticking(const Mat& M, const Vec& b, const Mat& A, const Vec& gamma, const Vec& dq,
                    Idx free, const Vec& breakaway, double alpha, Vec& ddq, Vec& lam) {
  const Eigen::Index n = M.rows(), m = A.rows();
  Vec applied = Vec::Zero(n);
  const Eigen::LLT<Mat> llt(M);
  if (llt.info() != Eigen::Success) throw CoreError("LinAlgError", "Matrix is not positive definite");
  while (true) {
    const Eigen::Index k = free.size();
    Mat rows = Mat::Zero(m + k, n);
    rows.topRows(m) = A;
    Vec rhs(m + k);
    rhs.head(m) = gamma;
    for (Eigen::Index j = 0; j < k; ++j) {
      rows(m + j, free[j]) = 1.0;
      rhs[m + j] = -2.0 * alpha * dq[free[j]];
    }
    Mat B(n, 1 + m + k);
    B.col(0) = b + applied;
    B.rightCols(m + k) = rows.transpose();
    const Mat X = llt.solve(B);
    const Mat S = rows * X.rightCols(m + k);
    if (k) {
      const Vec sv = Eigen::JacobiSVD<Mat>(S).singularValues();
      const double cond = sv[0] / sv[sv.size() - 1];
      if (cond > 1e10 || std::isnan(cond)) {
        // release the stuck joint that moves the contact most along the normals
        size_t best = 0;
        double best_norm = -1.0;
        for (size_t j = 0; j < free.size(); ++j) {
          const double nrm = A.col(free[j]).norm();
          if (nrm > best_norm) best_norm = nrm, best = j;
        }
        free.erase(free.begin() + best);
        continue;
      }
    }
    const Vec mult = S.partialPivLu().solve(Vec(rhs - rows * X.col(0)));
    Idx keep;
    bool slipped = false;
    for (Eigen::Index j = 0; j < k; ++j) {
      const int i = free[j];
      const double f = mult[m + j];
      if (std::abs(f) > breakaway[i]) {
        applied[i] += breakaway[i] * sign(f);
        slipped = true;
      } else {
        keep.push_back(i);
      }
    }
    if (!slipped) {
      ddq = X.col(0) + X.rightCols(m + k) * mult;
      lam = mult.head(m);
      return;
    }
    free = keep;
  }
}

}  // namespace

Vec Plant::tangential_torque(const Vec& dq) {
  // friction.py::TangentialFriction.torque with a constant normal (a plane)
  const auto Jf = kin->frame_jacobian(tangential_frame);
  Mat Jp;
  if (!tangential_offset) {
    Jp = Jf.topRows<3>();
  } else {
    const Vec3 r = kin->data.oMf[tangential_frame].rotation() * tangential_point;
    Jp = Jf.topRows<3>() - skew(r) * Jf.bottomRows<3>();
  }
  const Vec3 pdot = Jp * dq;
  const Vec3 pn = tangential_n * tangential_n.dot(pdot);
  const Vec3 w = tangential_normal_dir ? pn : Vec3(pdot - pn);
  const double nw = std::sqrt(w.dot(w));
  const double gain = t_viscous + (nw > 0.0 ? t_coulomb / nw : 0.0);
  return Jp.transpose() * (gain * w);
}

Vec Plant::external_forces(const Vec& q, const Vec& dq, double t) {
  // TruePlant.external_forces: friction + surface friction + disturbance
  (void)q;
  bool any = false;
  Vec f;
  if (has_friction) {
    f = friction_torque(dq);
    any = true;
  }
  if (has_tangential) {
    const Vec ft = tangential_torque(dq);
    if (any)
      f += ft;
    else
      f = ft;
    any = true;
  }
  if (has_disturbance) {
    const Vec d = disturbance.value(t);
    f = any ? Vec(d + f) : d;
    any = true;
  }
  return any ? f : Vec::Zero(n);
}

Vec Plant::external_forces_at(const Vec& q, const Vec& dq, double t) {
  kin->configure(q, &dq);
  return external_forces(q, dq, t);
}

Vec Plant::bias(const Vec& q, const Vec& dq) {  // TruePlant._bias
  const Vec nle = pinocchio::nonLinearEffects(dyn->model, dyn->data, q, dq);
  if (u_coriolis == u_gravity) return u_coriolis != 0.0 ? Vec((1.0 + u_coriolis) * nle) : nle;
  const Vec g = pinocchio::computeGeneralizedGravity(dyn->model, dyn->data, q);
  return (1.0 + u_coriolis) * (nle - g) + (1.0 + u_gravity) * g;
}

PlantSolution Plant::solve(double t, const Vec& q, const Vec& dq, const Vec& tau) {
  // TruePlant.solve (the "kkt" solver; _solve_single for m = 1)
  kin->configure(q, &dq);
  const Values values = constraint->evaluate(*kin, q, &dq, t, true);
  const Vec extra = external_forces(q, dq, t);
  const Vec b0 = bias(q, dq);
  const Idx stuck = sticking(dq);
  if (!stuck.empty()) {  // TruePlant._solve_stuck
    PlantSolution sol;
    sol.phi = values.phi;
    const Vec phi_dot = values.A * dq + values.phi_t;
    const Vec gamma = -values.drift - two_alpha * phi_dot - beta_sq * values.phi;
    solve_sticking(mass_matrix(q), tau - b0 - extra, values.A, gamma, dq, stuck, breakaway,
                   stick_alpha, sol.ddq, sol.lam);
    return sol;
  }
  pinocchio::crba(dyn->model, dyn->data, q);  // fills the upper triangle
  Mat M = dyn->data.M;
  if (u_mass != 0.0) M *= 1.0 + u_mass;
  Eigen::LLT<Mat, Eigen::Upper> llt(M);
  if (llt.info() != Eigen::Success)
    throw CoreError("LinAlgError",
                    "the true mass matrix is not positive definite at q = " + rounded(q, 17));
  const Mat& A = values.A;
  PlantSolution sol;
  sol.phi = values.phi;
  const Vec rhs_b = tau - b0 - extra;
  if (m == 1) {
    const Vec a = A.row(0).transpose();
    const double phi_dot = a.dot(dq) + values.phi_t[0];
    const double gamma = -values.drift[0] - two_alpha * phi_dot - beta_sq * values.phi[0];
    const Vec b = llt.solve(rhs_b);
    const Vec x_a = llt.solve(a);
    const double lam = (gamma - a.dot(b)) / a.dot(x_a);
    sol.ddq = b + x_a * lam;
    sol.lam = Vec::Constant(1, lam);
    return sol;
  }
  const Vec phi_dot = A * dq + values.phi_t;
  const Vec gamma = -values.drift - two_alpha * phi_dot - beta_sq * values.phi;
  const Vec b = llt.solve(rhs_b);
  const Mat XA = llt.solve(Mat(A.transpose()));
  const Mat S = A * XA;
  const Vec r = gamma - A * b;
  sol.lam = solve_spd(S, r);
  sol.ddq = b + XA * sol.lam;
  return sol;
}

void Plant::project(Vec& q, Vec& dq, double t) {
  // TruePlant.project: q onto φ(·, t) = 0 (least-norm Gauss–Newton), then q̇ ← q̇ − A⁺(A q̇ + φ_t)
  auto static_values = [&](const Vec& qq) {  // TruePlant._static_values
    kin->configure(qq, nullptr);
    return constraint->evaluate(*kin, qq, nullptr, t, false);
  };
  Values values = static_values(q);
  double err = max_abs(values.phi);
  if (m == 1 && err <= ONE_STEP) {
    const Vec a = values.A.row(0).transpose();
    const double aa = a.dot(a);
    if (projection_tol < err) q -= a * (values.phi[0] / aa);
    const double r = a.dot(dq) + values.phi_t[0];
    dq = dq - a * (r / aa);
    return;
  }
  auto gn_step = [&]() {
    const Mat& A = values.A;
    q -= A.transpose() * solve_spd(A * A.transpose(), values.phi);
  };
  if (projection_tol < err && err <= ONE_STEP) {
    gn_step();
  } else {
    for (int i = 0; i < projection_iterations; ++i) {
      if (!(err > projection_tol)) break;
      gn_step();
      values = static_values(q);
      err = max_abs(values.phi);
    }
    if (err > projection_tol)
      throw CoreError("ProjectionError",
                      constraint->name + ": projection onto the true constraint did not " +
                          "converge at t = " + fmt("%g", t) + ": |φ| = " + fmt("%.3g", err) +
                          " after " + std::to_string(projection_iterations) +
                          " Gauss-Newton steps");
  }
  const Mat& A = values.A;
  const Vec r = A * dq + values.phi_t;
  dq = dq - A.transpose() * solve_spd(A * A.transpose(), r);
}

// --- the closed loop ---------------------------------------------------------------------------

Vec Run::rhs(double t, const Vec& X, bool is_held, Eval& ev) {
  // ClosedLoop.rhs (no measurement noise, no force low-pass)
  const Vec q = X.head(n), dq = X.segment(n, n);
  ev.out = is_held ? held : law->compute(t, q, dq, X.segment(2 * n, nc));
  const PlantSolution sol = plant->solve(t, q, dq, ev.out.tau);
  ev.lam = sol.lam;
  ev.lam_meas = sol.lam;
  ev.phi = sol.phi;
  Vec dX(X.size());
  dX.head(n) = dq;
  dX.segment(n, n) = sol.ddq;
  if (nc) dX.segment(2 * n, nc) = is_held ? Vec::Zero(nc) : law->derivative(ev.out, ev.lam_meas);
  return dX;
}

Vec Run::sample(double t, const Vec& X, double period) {
  // ClosedLoop.sample: zero-order hold, x_c ← x_c + T ẋ_c
  held = law->compute(t, X.head(n), X.segment(n, n), X.segment(2 * n, nc));
  if (!nc) return X;
  Eval ev;
  rhs(t, X, true, ev);
  Vec out = X;
  out.segment(2 * n, nc) = X.segment(2 * n, nc) + period * law->derivative(held, ev.lam_meas);
  return out;
}

Vec Run::step(double t, const Vec& X, double h, const Vec& first, bool is_held) {
  // integrator.py: RK4.step, RK2.step, SemiImplicitEuler.step
  Eval ev;
  if (opt.integrator == "rk4") {
    const Vec& k1 = first;
    const Vec k2 = rhs(t + 0.5 * h, X + (0.5 * h) * k1, is_held, ev);
    const Vec k3 = rhs(t + 0.5 * h, X + (0.5 * h) * k2, is_held, ev);
    const Vec k4 = rhs(t + h, X + h * k3, is_held, ev);
    return X + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
  }
  if (opt.integrator == "rk2") {
    const Vec k2 = rhs(t + 0.5 * h, X + (0.5 * h) * first, is_held, ev);
    return X + h * k2;
  }
  Vec out = X + h * first;
  out.head(n) = X.head(n) + h * out.segment(n, n);
  return out;
}

int Run::row_size() const {
  // t, q, dq, lam, lam_d, q1d, dq1d, tau, theta_hat, e_m, s, e_f, phi, lam_meas, v_a
  const int n1 = n - m, r = law->r;
  const int ext = law->computed_torque                        ? m       // lam_int
                  : law->force_extension == "integral"        ? m       // force_integral
                  : law->force_extension == "normal_adaptive" ? m + r   // η, θ̂_n
                                                              : 0;
  return 1 + n + n + m + m + n1 + n1 + n + r + n1 + n1 + m + m + m + n1 + ext;
}

void Run::append_row(double t, const Vec& X, const Eval& ev) {
  // ClosedLoop.row: the references from the law when it evaluated them at this t
  const ControlOutput& o = ev.out;
  Vec q1d, dq1d, lam_d;
  if (o.t == t) {
    q1d = o.q1d, dq1d = o.dq1d, lam_d = o.lam_d;
  } else {
    q1d = law->q1d.value(t), dq1d = law->q1d.first(t), lam_d = law->lambda_d.value(t);
  }
  const Vec q = X.head(n);
  const Vec e_m = q1d - take(q, plant->constraint->q1);
  auto put = [&](const Vec& v) { rows.insert(rows.end(), v.data(), v.data() + v.size()); };
  rows.push_back(t);
  put(q);
  put(X.segment(n, n));
  put(ev.lam);
  put(lam_d);
  put(q1d);
  put(dq1d);
  put(o.tau);
  put(o.theta_hat);
  put(e_m);
  put(o.s);
  put(o.e_f);
  put(ev.phi);
  put(ev.lam_meas);
  put(o.v_a);
  // the extension's signals (law.py: force_integral; normal_feedforward, theta_hat_normal)
  if (law->computed_torque) {
    put(o.eta);  // lam_int
  } else {
    if (law->force_extension == "integral" || law->force_extension == "normal_adaptive")
      put(o.eta);
    if (law->force_extension == "normal_adaptive") put(o.theta_n);
  }
  ++n_rows;
}

std::string Run::problem(const Vec& first, const Eval& ev) const {  // closed_loop._problem
  if (!finite(first) || !finite(ev.lam)) return "the accelerations or λ are not finite";
  const double resid = max_abs(ev.phi);
  if (!(resid <= opt.max_residual))
    return "|φ_true| = " + fmt("%.3g", resid) + " exceeds max_residual = " +
           fmt("%g", opt.max_residual);
  const double peak = max_abs(ev.out.tau);
  if (!(peak <= opt.max_torque))
    return "|τ| = " + fmt("%.3g", peak) + " exceeds max_torque = " + fmt("%g", opt.max_torque);
  return "";
}

long Run::advance(long max_steps) {
  // closed_loop.run's loop body; stops after max_steps steps, at the end or at a failure
  const double h = opt.step;
  const double period = opt.per_sample * h;
  long taken = 0;
  try {
    while (!done && taken < max_steps) {
      t = opt.t0 + k * h;
      if (!finite(X)) {
        status = "diverged", message = "the state is not finite (NaN or infinity)";
        done = true;
        break;
      }
      const bool is_held = opt.per_sample > 0;
      if (is_held && k % opt.per_sample == 0 && k < opt.n_steps) X = sample(t, X, period);
      Eval ev;
      const Vec first = rhs(t, X, is_held, ev);
      const bool last = k == opt.n_steps;
      const std::string prob = problem(first, ev);
      if (!prob.empty() || last || k % opt.log_every == 0) append_row(t, X, ev);
      if (!prob.empty()) {
        status = "diverged", message = prob;
        done = true;
        break;
      }
      if (last) {
        done = true;
        break;
      }
      X = step(t, X, h, first, is_held);
      ++k;
      ++taken;
      if (opt.project_every_step && finite(X)) {
        Vec q = X.head(n), dq = X.segment(n, n);
        plant->project(q, dq, opt.t0 + k * h);
        X.head(n) = q;
        X.segment(n, n) = dq;
      }
    }
  } catch (const CoreError& exc) {
    status = exc.kind, message = exc.what();
    done = true;
  } catch (const std::exception& exc) {
    status = "RuntimeError", message = exc.what();
    done = true;
  }
  return taken;
}

}  // namespace hfcore
