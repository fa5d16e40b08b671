// The law part (law.hpp): the constants derived from the records, the paper's law (9)–(13)
// with (5) and (10)–(11), its regressors and projections (control/law.py, robust.py,
// projection.py, parameters.py, models/paper_two_link.py).
#include "law.hpp"

#include "numeric.hpp"

namespace hfcore {

Gain::Gain(const Mat& G) : matrix(G), diagonal(G.diagonal()) {  // GainOperator.__init__
  is_diagonal = G.size() == 0 || (G - Mat(diagonal.asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
}

Vec Gain::operator()(const Vec& x) const {  // GainOperator.__call__
  if (is_diagonal) return diagonal.cwiseProduct(x);
  return matrix * x;
}

void Gain::apply(const Vec& x, Vec& out) const {  // GainOperator.__call__, into out
  if (is_diagonal)
    out = diagonal.cwiseProduct(x);
  else
    out.noalias() = matrix * x;
}

namespace {

int standard_columns(const StandardRegressorParams& params, const Kinematics& model) {
  // StandardParameterization: 10 inertial columns per joint, the friction columns (q̇, the
  // Coulomb column) per joint or shared, one armature column per joint
  const int nv = model.nv();
  const int n_fric = params.friction == RegressorFriction::joint    ? nv
                     : params.friction == RegressorFriction::shared ? 1
                                                                    : 0;
  return 10 * (model.njoints() - 1) + 2 * n_fric + (params.armature ? nv : 0);
}

std::shared_ptr<Kinematics> with_double_gravity(const Kinematics& model) {
  auto out = model.copy();
  out->scale_gravity(2.0);
  return out;
}

std::shared_ptr<const RegressorProducts> recursion_of(Kinematics& model) {
  // the recursion when it takes every joint of the model (else the law forms Y)
  if (!RegressorProducts::unsupported(model).empty()) return nullptr;
  return std::make_shared<const RegressorProducts>(model);
}

}  // namespace

Regressor::Regressor(const PaperRegressorParams& params)
    : standard(false), paper(params), pin(), n_inertial(0), n_standard(0) {}

Regressor::Regressor(const StandardRegressorParams& params, std::shared_ptr<Kinematics> model)
    : standard(true),
      paper(),
      pin(params),
      reg(std::move(model)),
      reg_2g(with_double_gravity(*reg)),
      n_inertial(10 * (reg->njoints() - 1)),
      n_standard(standard_columns(params, *reg)),
      recursion(recursion_of(*reg)) {
  for (const int c : params.columns)
    if (c < 0 || c >= n_standard)
      throw std::invalid_argument("a base column outside the standard regressor's columns");
}

namespace {

// projection.py::Projection.__init__: M_i², 1/(ε² + 2 ε M_i) of (11)
Vec squares(const Vec& M) { return M.cwiseProduct(M); }
Vec inverse_denominator(const Vec& M, double eps) {
  return (eps * eps + (2.0 * eps) * M.array()).inverse().matrix();
}

bool kind_is(const ControllerParams& c, ControllerKind k) { return c.kind == k; }

// out (+)= J x for a J of eq. (2)'s shape (state.py::velocity_map, velocity_map_rate): the
// rows q2 dense and the rows q1 those of E1 (``identity``: J = E1 − E2 A2⁻¹ A1) or zero
// (J̇ = −E2 A2⁻¹ Ȧ J): the rows q2 only are products, without the n1 (n − 1) products by zero.
void map_times(const Mat& J, const Constraint& c, bool identity, const Vec& x, Vec& out,
               bool add) {
  if (!add) out.setZero(J.rows());
  if (identity)
    for (Eigen::Index i = 0; i < J.cols(); ++i) out[c.p.q1[size_t(i)]] += x[i];
  for (const int k : c.p.q2) out[k] += J.row(k).dot(x);
}

// law.py::_regressor_products: the template of W = [J* s, E2] (J* s when adapting, E2 when the
// rows E2ᵀ Y are used); empty when Y is formed
Mat product_columns(bool recursive, bool adapt, bool rows, const Constraint& c) {
  if (!recursive) return Mat::Zero(c.n, 0);
  const int first = adapt ? 1 : 0, m = rows ? c.m : 0;
  Mat W = Mat::Zero(c.n, first + m);
  for (int j = 0; j < m; ++j) W(c.p.q2[j], first + j) = 1.0;  // e_k: (Yᵀ e_k)ᵀ = row k of Y
  return W;
}

}  // namespace

Law::Law(std::shared_ptr<Constraint> c, std::shared_ptr<Kinematics> k,
         const ControllerParams& ctl, const LawGains& g, const LawOptions& opt,
         std::shared_ptr<const Regressor> regressor, const Signal& q1d_, const Signal& lambda_d_,
         std::shared_ptr<Kinematics> robot_)
    : constraint(std::move(c)),
      kin(std::move(k)),
      controller(ctl),
      gains(g),
      options(opt),
      reg(std::move(regressor)),
      q1d(q1d_),
      lambda_d(lambda_d_),
      robot(std::move(robot_)),
      n(constraint->n),
      m(constraint->m),
      n1(n - m),
      r(int(g.theta0.size())),
      // baselines.py: no_robust drops v_a, no_adaptation the update (10)
      use_robust(!kind_is(ctl, ControllerKind::no_robust)),
      adapt(!kind_is(ctl, ControllerKind::no_adaptation)),
      computed_torque(kind_is(ctl, ControllerKind::computed_torque)),
      ct_regressor(computed_torque && ctl.model == CtModel::parameterization),
      evaluate_at_measured(opt.evaluate_at == EvaluationPoint::measured),
      jacobian_at_measured(opt.jacobian_at == EvaluationPoint::measured),
      // law.py::_force_extension: the composite term needs adaptation (else it is left out)
      force_extension(computed_torque ? ForceExtension::none
                      : opt.force_extension == ForceExtension::composite &&
                              kind_is(ctl, ControllerKind::no_adaptation)
                          ? ForceExtension::none
                          : opt.force_extension),
      Lm(g.Lambda_m),
      K(g.K),
      Gamma(g.Gamma),
      two_Pm(2.0 * g.Pm),                              // RobustTerm: 2 Pm
      filter((1.0 + g.gamma * g.gamma) * g.Lambda_f),  // force_filter.py::filter_gain
      Kp(g.Kp),
      Kd(g.Kd),
      M2(squares(g.M)),
      inv_den(inverse_denominator(g.M, g.epsilon)),
      // ForceIntegral: the anti-windup projection with M = L, ε = INTEGRAL_EPSILON · L
      int_M2(squares(Vec::Constant(m, g.integral_limit))),
      int_inv_den(inverse_denominator(Vec::Constant(m, g.integral_limit),
                                      INTEGRAL_EPSILON * g.integral_limit)),
      coefficient(0.25 * g.k_theta * (g.delta * g.delta)),  // RobustTerm: ¼ kθ δ²
      y2_fixed(opt.y2_norm == Y2Norm::online ? NaN : opt.y2_bound * opt.y2_bound),
      recursive(!computed_torque && opt.regressor != RegressorForm::explicit_ && reg != nullptr &&
                reg->recursion != nullptr),
      product_columns(hfcore::product_columns(
          recursive, adapt,
          force_extension == ForceExtension::normal_adaptive ||
              force_extension == ForceExtension::composite ||
              (use_robust && std::isnan(y2_fixed)),
          *constraint)),
      share_placements(recursive && evaluate_at_measured && !jacobian_at_measured &&
                       RegressorProducts::same_model(*reg->reg, *constraint->residual_kin)) {
  if (reg == nullptr && !(computed_torque && !ct_regressor))
    throw std::invalid_argument("the law needs a regressor");
  if (computed_torque && !ct_regressor && robot == nullptr)
    throw std::invalid_argument("the computed-torque law on the robot model needs the robot");
}

void Law::terms_at(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J,
                   Mat& Jd, Mat& A) const {
  // MotionForceController._terms_at (without v, v̇: the paper's law does not use them)
  const Constraint& c = *constraint;
  kin->configure(q, &dq, false);
  Values& values = w.values;
  c.evaluate(*kin, q, &dq, t, true, values);
  if (known == nullptr) {
    c.velocity_map(values.A, values.phi_t, q, w.own);
    known = &w.own;
  }
  J = known->J;
  c.velocity_map_rate(known->inv, values.A_dot, known->J, Jd);
  A = values.A;
}

// MotionForceController.nominal_terms: ψ*'s Newton solve from the measured q, its failure a
// ControlError naming the measured q1
void psi_for_law(const Constraint& c, const Vec& q, double t, Vec& q_m, Values& at_q,
                 Values& at_q_m, Kinematics* at_q_kin) {
  try {
    c.psi_from_state(q, t, q_m, at_q, at_q_m, at_q_kin);
  } catch (const CoreError& exc) {
    if (exc.kind != "ProjectionError" && exc.kind != "SingularPartitionError") throw;
    throw CoreError("ControlError",
                    "no q2 = ψ*(q1, t) on the nominal constraint '" + c.p.name +
                        "' for the measured q1 = " + rounded(take(q, c.p.q1), 6) + " at t = " +
                        fmt("%g", t) + " (needed for J*(q1)): " + exc.what());
  }
}


Kinematics* Law::nominal_terms(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd,
                               Mat& A) const {
  // MotionForceController.nominal_terms, for evaluate_at = "measured" (the q, q̇ of Y are
  // the measured ones; evaluate_at = "nominal_manifold" is not compiled)
  const Constraint& c = *constraint;
  if (jacobian_at_measured) {
    terms_at(q, dq, t, nullptr, J, Jd, A);
    return nullptr;
  }
  Vec& q_m = w.q_m;
  Values &at_q = w.at_q, &at_q_m = w.at_q_m;
  // the recursion's Y is at the measured q: ψ*'s first evaluation (at q) on the regressor's
  // model computes q's placements once for both
  Kinematics* placed = share_placements ? reg->reg.get() : nullptr;
  psi_for_law(c, q, t, q_m, at_q, at_q_m, placed);
  VelocityMap& known = w.known;
  c.velocity_map(at_q_m.A, at_q_m.phi_t, q_m, known);
  take(dq, c.p.q1, w.dq1_m);
  map_times(known.J, c, true, w.dq1_m, w.Jdq1, false);  // J* q̇1
  w.dq_m = w.Jdq1 + known.v;
  terms_at(q_m, w.dq_m, t, &known, J, Jd, A);
  A = at_q.A;  // A* at the measured q
  return placed;
}

void Regressor::standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                                   Mat& Y_out) const {
  // parameters.py::StandardParameterization.regressor_unchecked: two RNEA regressors,
  // R_2g(q, (q̇+u)/2, u̇) − R_g(q, (q̇−u)/2, 0), then the friction and armature columns
  const int nv = reg->nv();
  const Idx& columns = pin.columns;
  const double band = pin.coulomb_band;
  Vec& w1 = w.w1;
  w1 = dq + u;
  w1 *= 0.5;
  Mat& Y = columns.empty() ? Y_out : w.Ystd;
  Y.resize(nv, n_standard);  // the inertial columns are assigned next: zero the others only
  Y.rightCols(n_standard - n_inertial).setZero();
  Y.leftCols(n_inertial) =
      reg_2g->torque_regressor(q, w1, du);
  Vec &w2 = w.w2, &zero = w.zero;  // VectorXd: the exported instantiation
  w2 = dq - w1;
  zero.setZero(nv);
  Y.leftCols(n_inertial) -=
      reg->torque_regressor(q, w2, zero);
  int col = n_inertial;
  if (pin.friction == RegressorFriction::joint) {
    for (int i = 0; i < nv; ++i)
      Y(i, col + i) = dq[i], Y(i, col + nv + i) = coulomb_column(dq[i], band);
    col += 2 * nv;
  } else if (pin.friction == RegressorFriction::shared) {
    for (int i = 0; i < nv; ++i)
      Y(i, col) = dq[i], Y(i, col + 1) = coulomb_column(dq[i], band);
    col += 2;
  }
  if (pin.armature)
    for (int i = 0; i < nv; ++i) Y(i, col + i) = du[i];
  if (columns.empty()) return;
  Mat& base = Y_out;  // BaseParameterization.regressor_unchecked: Y[:, idx_1]
  base.resize(nv, columns.size());
  for (size_t j = 0; j < columns.size(); ++j) base.col(j) = Y.col(columns[j]);
}

void Regressor::products(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                         const Vec& theta, const Mat& W, Vec& y, Mat& YtW,
                         Kinematics* placed) const {
  // regressor_product.py::RegressorProducts.__call__: the recursion's inertial columns, then
  // the friction and armature columns (_extra), then the base columns Y[:, idx_1]
  const int nv = reg->nv(), k = int(W.cols());
  const Idx& columns = pin.columns;
  const Vec* full = &theta;
  if (!columns.empty()) {  // θ_b scattered into the standard columns
    w.full.setZero(n_standard);
    for (size_t j = 0; j < columns.size(); ++j) w.full[columns[j]] = theta[Eigen::Index(j)];
    full = &w.full;
  }
  Mat& out = columns.empty() ? YtW : w.YtWstd;
  out.resize(n_standard, k);
  (*recursion)(q, dq, u, du, full->head(n_inertial), W, y, out.topRows(n_inertial), placed);
  // (entry by entry: a row of a column-major matrix per joint was a block expression each,
  // their set-up costlier than the few products they hold)
  const double band = pin.coulomb_band;
  const Vec& th = *full;
  int row = n_inertial;
  if (pin.friction == RegressorFriction::joint) {
    for (int i = 0; i < nv; ++i) {
      const double c = coulomb_column(dq[i], band);
      y[i] += th[row + i] * dq[i] + th[row + nv + i] * c;
      for (int j = 0; j < k; ++j)
        out(row + i, j) = dq[i] * W(i, j), out(row + nv + i, j) = c * W(i, j);
    }
    row += 2 * nv;
  } else if (pin.friction == RegressorFriction::shared) {
    out.middleRows(row, 2).setZero();
    for (int i = 0; i < nv; ++i) {
      const double c = coulomb_column(dq[i], band);
      y[i] += th[row] * dq[i] + th[row + 1] * c;
      for (int j = 0; j < k; ++j) out(row, j) += dq[i] * W(i, j), out(row + 1, j) += c * W(i, j);
    }
    row += 2;
  }
  if (pin.armature)
    for (int i = 0; i < nv; ++i) {
      y[i] += th[row + i] * du[i];
      for (int j = 0; j < k; ++j) out(row + i, j) = du[i] * W(i, j);
    }
  if (columns.empty()) return;
  const int nb = int(columns.size());
  YtW.resize(nb, k);  // BaseParameterization: the rows idx_1
  for (int j = 0; j < k; ++j)
    for (int b = 0; b < nb; ++b) YtW(b, j) = out(columns[size_t(b)], j);
}

Mat Law::regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const {
  Mat Y;
  regressor(q, dq, u, du, Y);
  return Y;
}

void Law::regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du, Mat& Y) const {
  (*reg)(q, dq, u, du, Y);
}

void Regressor::operator()(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                           Mat& Y) const {
  if (standard) return standard_regressor(q, dq, u, du, Y);
  // models/paper_two_link.py::PaperTwoLinkParameterization.regressor_unchecked
  const double q1 = q[0], q2 = q[1], dq1 = dq[0], dq2 = dq[1], u1 = u[0], u2 = u[1],
               du1 = du[0], du2 = du[1];
  const double k = paper.kappa, g = paper.g, band = paper.coulomb_band;
  const double c2 = std::cos(q2), s2 = std::sin(q2);
  const double gc1 = g * std::cos(q1), gc12 = g * std::cos(q1 + q2);
  Y.resize(2, 6);
  Y << k * du1, k * (2.0 * c2 * du1 + c2 * du2 - s2 * dq2 * u1 - s2 * (dq1 + dq2) * u2),
      k * (du2 + gc12), k * gc1, dq1, coulomb_column(dq1, band),  //
      0.0, k * (c2 * du1 + s2 * dq1 * u1), k * (du1 + du2 + gc12), 0.0, dq2,
      coulomb_column(dq2, band);
}
ControlOutput Law::compute(double t, const Vec& q, const Vec& dq, const Vec& x) const {
  ControlOutput out;
  compute(t, q, dq, x, out);
  return out;
}

void Law::compute(double t, const Vec& q, const Vec& dq, const Vec& x, ControlOutput& out) const {
  // RobustAdaptiveController.compute: τ of (9) with v_a of (13), ρ of (10); into out, the
  // intermediate vectors in the scratch buffers w (the same expressions, no allocation)
  const Constraint& c = *constraint;
  out.t = t;
  if (computed_torque) {  // ComputedTorqueController.compute
    out = compute_computed_torque(t, q, dq, x);
    return;
  }
  Mat &J = w.J, &Jd = w.Jd, &A = w.A;
  // evaluate_at = "nominal_manifold": Y's (q, q̇) = (q_m, q̇_m) (NominalTerms.q)
  Vec &q_m = w.q_e, &dq_m = w.dq_e;
  Kinematics* placed = nullptr;  // the regressor's model configured at q (nominal_terms)
  if (evaluate_at_measured)
    placed = nominal_terms(q, dq, t, J, Jd, A);
  else
    nominal_terms_manifold(q, dq, t, J, Jd, A, q_m, dq_m);
  const Vec& q_e = evaluate_at_measured ? q : q_m;
  const Vec& dq_e = evaluate_at_measured ? dq : dq_m;
  out.theta_hat = x.head(r);
  out.e_f = x.segment(r, m);
  Vec& ddq1d = w.ddq1d;
  if (t != w.ref_t) {  // law.py::_references (memoised per t: RK4's two mid-step calls)
    q1d.value(t, w.ref_q1d, w.ref_dq1d, ddq1d);
    lambda_d.value(t, w.ref_lam_d, w.lam_d_dot, w.lam_d_ddot);
    w.ref_t = t;
  }
  out.q1d = w.ref_q1d, out.dq1d = w.ref_dq1d, out.lam_d = w.ref_lam_d;
  Vec &q1 = w.q1, &dq1 = w.dq1;
  take(q_e, c.p.q1, q1);  // the measured q1 in both modes
  take(dq_e, c.p.q1, dq1);
  // errors.py::motion_errors
  out.e_m = out.q1d - q1;
  Vec& de_m = w.de_m;
  de_m = out.dq1d - dq1;
  Vec &q_a = w.q_a, &dq_a = w.dq_a;
  Lm.apply(out.e_m, q_a);  // q_a = Λm e_m + q̇1d
  q_a += out.dq1d;
  Lm.apply(de_m, dq_a);  // q̇_a = Λm ė_m + q̈1d
  dq_a += ddq1d;
  out.s = q_a - dq1;
  Vec &u = w.u, &du = w.du;
  map_times(J, c, true, q_a, u, false);  // u = J q_a
  map_times(Jd, c, false, q_a, du, false);  // u̇ = J̇ q_a + J q̇_a
  map_times(J, c, true, dq_a, du, true);
  Mat& rows = w.rows;  // E2ᵀ Y (m × r)
  if (!recursive) {
    Mat& Y = w.Y;
    regressor(q_e, dq_e, u, du, Y);
    gemv(Y, out.theta_hat, w.y_theta, false);  // Y θ̂
    rows.resize(m, r);
    for (int j = 0; j < m; ++j) rows.row(j) = Y.row(c.p.q2[j]);
    if (adapt) {
      map_times(J, c, true, out.s, w.Js, false);
      w.YtJs.noalias() = Y.transpose() * w.Js;
    }
  } else {  // Y θ̂ and Yᵀ [J* s, E2] by the recursion, Y not formed
    Mat& W = w.W;
    W = product_columns;
    if (adapt) {
      map_times(J, c, true, out.s, w.Js, false);
      W.col(0) = w.Js;
    }
    reg->products(q_e, dq_e, u, du, out.theta_hat, W, w.y_theta, w.YtW, placed);
    const int first = adapt ? 1 : 0;
    if (adapt) w.YtJs = w.YtW.col(0);
    rows = w.YtW.rightCols(W.cols() - first).transpose();
  }
  Vec& force = w.force;
  force = out.lam_d + gains.kf * out.e_f;
  if (force_extension != ForceExtension::none) extension_force(out, x, rows, A, force);  // + η
  if (m == 1) {
    out.tau = w.y_theta - A.row(0).transpose() * force[0];
  } else {
    out.tau.noalias() = w.y_theta - A.transpose() * force;
  }
  Vec& motion = w.motion;
  K.apply(out.s, motion);
  if (use_robust) {
    double y2_sq = y2_fixed;
    if (std::isnan(y2_sq)) {  // robust.py::y2_norm_squared (of the rows E2ᵀ Y)
      if (m == 1) {
        y2_sq = rows.row(0).dot(rows.row(0));
      } else {
        Mat& G = w.Gy;
        G.noalias() = rows * rows.transpose();
        if (m == 2) {
          const double a = G(0, 0), b = G(0, 1), cc = G(1, 1);
          y2_sq = 0.5 * (a + cc) + std::sqrt(0.25 * (a - cc) * (a - cc) + b * b);
        } else {
          y2_sq = Eigen::SelfAdjointEigenSolver<Mat>(G).eigenvalues().maxCoeff();
        }
      }
    }
    // robust.py::RobustTerm.__call__ (13)
    const double gain = coefficient * y2_sq + gains.km * out.e_m.dot(out.e_m);
    two_Pm.apply(out.e_m, out.v_a);  // v_a = 2 Pm e_m + gain s
    out.v_a += gain * out.s;
    motion = motion + out.v_a;
  } else {
    out.v_a.setZero(n1);
  }
  for (int i = 0; i < n1; ++i) out.tau[c.p.q1[i]] += motion[i];  // + E1 (K s + v_a)
  out.has_rho = adapt;
  if (adapt) Gamma.apply(w.YtJs, out.rho);  // ρ = Γ Yᵀ J* s (10)
  if (!out.tau.allFinite()) {  // MotionForceController._check_tau
    std::ostringstream s;
    s << "RobustAdaptiveController: the torque is not finite at t = " << fmt("%g", t);
    throw CoreError("NonFiniteError", s.str());
  }
}

Vec Law::project(const Vec& theta_hat, const Vec& rho) const {
  Vec out;
  project(theta_hat, rho, out);
  return out;
}

void Law::project(const Vec& theta_hat, const Vec& rho, Vec& out) const {
  // projection.py::Projection.__call__ (11), Remark 2, none (into out)
  if (options.projection == ProjectionKind::pomet_praly) {
    pomet_praly(theta_hat, rho, M2, inv_den, out);
    return;
  }
  if (options.projection == ProjectionKind::simplified) {
    out = rho;
    for (int i = 0; i < r; ++i)
      if (!(std::abs(theta_hat[i]) <= gains.M[i])) out[i] = 0.0;
    return;
  }
  out = rho;
}

Vec Law::derivative(const ControlOutput& out, const Vec& lam) const {
  Vec dx;
  derivative(out, lam, dx);
  return dx;
}

void Law::derivative(const ControlOutput& out, const Vec& lam, Vec& dx) const {
  // RobustAdaptiveController.derivative: [Proj(θ̂, ρ) (10)–(11); λ̃ − (1 + γ²) Λf e_f (5)]
  if (!lam.allFinite())
    throw CoreError("NonFiniteError", "lambda for constraint '" + constraint->p.name +
                                          "' must be finite");
  if (computed_torque) {  // ComputedTorqueController.derivative: ż = λ̃
    dx = out.lam_d - lam;
    return;
  }
  Vec &lam_tilde = w.lam_tilde, &de_f = w.de_f;
  lam_tilde = out.lam_d - lam;        // errors.py::force_error
  filter.apply(out.e_f, w.filtered);  // force_filter.py::force_filter_rate
  de_f = lam_tilde - w.filtered;
  if (force_extension != ForceExtension::none) {
    dx = extension_derivative(out, lam_tilde, de_f);
    return;
  }
  dx.resize(r + m);
  if (out.has_rho) {
    project(out.theta_hat, out.rho, w.projected);
    dx.head(r) = w.projected;
  } else {
    dx.head(r).setZero();
  }
  dx.tail(m) = de_f;
}

}  // namespace hfcore
