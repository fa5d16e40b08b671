// The law part beyond the paper's default options (law.hpp): evaluate_at = "nominal_manifold",
// the force extensions (control/force_extension.py) and the computed-torque baseline
// (control/baselines.py::ComputedTorqueController).
#include "law.hpp"

#include "numeric.hpp"

namespace hfcore {

int Law::state_size() const {
  // RobustAdaptiveController.state_size: r + m, + m (integral η), + r (normal θ̂_n);
  // ComputedTorqueController.state_size: m
  if (computed_torque) return m;
  if (force_extension == ForceExtension::integral) return r + 2 * m;
  if (force_extension == ForceExtension::normal_adaptive) return 2 * r + m;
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
  dq_m = known.J * take(dq, c.p.q1) + known.v;
  if (!jacobian_at_measured) {
    terms_at(q_m, dq_m, t, &known, J, Jd, A);  // A* = A*(q_m) of the same evaluation
    return;
  }
  terms_at(q, dq, t, nullptr, J, Jd, A);  // J* at the measured q
  A = at_q_m.A;                          // A* at q_m
}

Mat Law::normal_regressor(const Mat& rows, const Mat& A) const {
  // force_extension.py::normal_rows_regressor: Y_n = A2*⁻ᵀ E2ᵀ Y (m×r), A2* = A* E2, of the
  // rows E2ᵀ Y
  const Idx& q2 = constraint->p.q2;
  Mat A2t(m, m);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) A2t(i, j) = A(j, q2[i]);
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
  return Gamma(Y_n.transpose() * z) * (-gains.kc / norm);
}

void Law::extension_force(ControlOutput& out, const Vec& x, const Mat& rows, const Mat& A,
                          Vec& force) const {
  // RobustAdaptiveController.compute, the extension's terms: λd + kf e_f + η
  if (force_extension == ForceExtension::integral) {
    out.eta = x.segment(r + m, m);
    out.eta_signal = "force_integral";
    force = force + out.eta;  // the integral's normal force
  } else if (force_extension == ForceExtension::normal_adaptive) {
    out.eta_signal = "normal_feedforward";
    out.Y_n = normal_regressor(rows, A);
    out.theta_n = x.segment(r + m, r);
    out.eta = out.Y_n * (out.theta_hat - out.theta_n);  // NormalAdaptation.force
    force = force + out.eta;                            // the normal rows get Y_n θ̂_n
  } else if (force_extension == ForceExtension::composite && adapt) {
    out.Y_n = normal_regressor(rows, A);  // for ρ_c in derivative (law.py: from cache Y, A*)
  }
}

Vec Law::extension_derivative(const ControlOutput& out, const Vec& lam_tilde,
                              const Vec& de_f) const {
  // RobustAdaptiveController.derivative with a force extension
  Vec dx(state_size());
  if (force_extension == ForceExtension::composite && out.has_rho) {
    // ρ + ρ_c, z = λ̃ + kf e_f the normal prediction error
    const Vec rho = out.rho + composite_rate(out.Y_n, lam_tilde + gains.kf * out.e_f);
    dx.head(r) = project(out.theta_hat, rho);
  } else {
    dx.head(r) = out.has_rho ? project(out.theta_hat, out.rho) : Vec::Zero(r);
  }
  dx.segment(r, m) = de_f;
  if (force_extension == ForceExtension::integral) {  // ForceIntegral.rate: η̇ = Proj_η(η, ki_f λ̃)
    dx.tail(m) = pomet_praly(out.eta, gains.ki_f * lam_tilde, int_M2, int_inv_den);
  } else if (force_extension == ForceExtension::normal_adaptive) {
    // NormalAdaptation.rate: θ̂̇_n = Proj(θ̂_n, ρ_c(Y_n, z_n)), z_n = λ̃ + kf e_f
    const Vec z_n = lam_tilde + gains.kf * out.e_f;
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
  const Vec dqm = known.J * take(dq, c.p.q1) + known.v;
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
  const Vec q1 = take(q_e, c.p.q1), dq1 = take(dq_e, c.p.q1);
  // errors.py::motion_errors (e_m, ė_m, s)
  out.e_m = out.q1d - q1;
  const Vec de_m = out.dq1d - dq1;
  const Vec q_a = Lm(out.e_m) + out.dq1d;
  out.s = q_a - dq1;
  const Vec a1 = ddq1d + Kd(de_m) + Kp(out.e_m);
  const Vec a = J * a1 + Jd * dq1 + vd;  // desired q̈ on the constraint
  if (ct_regressor) {  // model "parameterization": M* a + h* = Y(q, q̇, q̇, a) θ̂(0)
    out.tau = regressor(q_e, dq_e, dq_e, a) * gains.theta0;
  } else {  // Robot.mass_matrix (CRBA, the upper triangle mirrored) and Robot.bias (C q̇ + g)
    const Mat Mq = robot->mass_matrix(q_e);
    const Vec h = robot->nonlinear_effects(q_e, dq_e);
    out.tau = Mq * a + h;
  }
  const Vec z = x.head(m);
  out.tau = out.tau - A.transpose() * (out.lam_d + gains.ki * z);
  out.e_f = Vec::Zero(m);
  out.theta_hat = gains.theta0;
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
}  // namespace hfcore
