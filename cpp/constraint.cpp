// The constraint part (constraint.hpp): FrameConstraint.evaluate / .residual on a surface
// kind, the ψ solver (psi.py::ManifoldSolver) and the velocity map (state.py).
#include "constraint.hpp"

#include "numeric.hpp"

namespace hfcore {

namespace {

int frame_of(const Kinematics& kin, const std::string& frame) {
  const int id = kin.frame_id(frame);
  if (id < 0) throw std::invalid_argument("the robot has no frame '" + frame + "'");
  return id;
}

}  // namespace

Constraint::Constraint(const ConstraintParams& params, std::unique_ptr<const Surface> s,
                       std::shared_ptr<Kinematics> kin)
    : p(params),
      surface(std::move(s)),
      residual_kin(std::move(kin)),
      n(residual_kin->nv()),
      m(surface->rows()),
      frame_id(frame_of(*residual_kin, params.frame)),
      has_offset(params.local_point.cwiseAbs().maxCoeff() != 0.0),  // np.any(local_point)
      moving(params.motion.size > 0) {
  if (int(p.q2.size()) != m || int(p.q1.size()) != n - m)
    throw std::invalid_argument(p.name + ": the partition's q1, q2 do not have n − m, m entries");
}

void Constraint::motion_at(double t) const {
  // constraints/motion.py: the motion's (d, ḋ, d̈) memoised per instant
  if (t == w.motion_t) return;
  p.motion.value(t, w.motion_d, w.motion_dd, w.motion_ddd);
  w.motion_t = t;
}

void Constraint::surface_at(const Vec3& x, double t, Vec& h, Mat& G, Vec& h_t) const {
  if (!moving) {
    surface->residual(x, nullptr, p.name, h, G, h_t);
    return;
  }
  motion_at(t);
  const MotionAt motion{w.motion_d, w.motion_dd, w.motion_ddd};
  surface->residual(x, &motion, p.name, h, G, h_t);
}

Values Constraint::evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t,
                            bool need_rates) const {
  Values v;
  evaluate(kin, q, dq, t, need_rates, v);
  return v;
}

void Constraint::evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t,
                          bool need_rates, Values& v) const {
  // FrameConstraint.evaluate (and _point for an offset contact point), constant G; the
  // temporaries of the expressions are the scratch buffers of their own types (w)
  const bool rates = need_rates && dq != nullptr;
  const Mat6x& Jf = kin.frame_jacobian_ref(frame_id);
  const Vec3 pf = kin.frame_translation(frame_id);
  Vec3 x;
  Mat& Jp = w.Jp;
  Mat& Jdp = w.Jdp;
  const bool direct = !has_offset;  // J_p, J̇_p are the top rows of J_f, J̇_f
  if (!has_offset) {
    x = pf;
    if (rates) kin.frame_jacobian_dot(frame_id, w.Jfd);
  } else {
    const Vec3 r = kin.frame_rotation(frame_id) * p.local_point;
    const auto B = point_transform(r);
    w.P3.noalias() = B * Jf;
    Jp = w.P3;
    x = pf + r;
    if (rates) {
      const Vec3 rdot = B.rightCols<3>() * (Jf.bottomRows<3>() * (*dq));
      kin.frame_jacobian_dot(frame_id, w.Jfd);
      w.P3d.noalias() = B * w.Jfd - skew(rdot) * Jf.bottomRows<3>();
      Jdp = w.P3d;
    }
  }
  if (surface->whole_state()) {  // φ of more than p (the expression kind): the kind's own
    if (direct) {
      Jp = Jf.topRows<3>();
      if (rates) Jdp = w.Jfd.topRows<3>();
    }
    v.rates = rates;
    surface->state_values(kin, x, Jp, rates ? &Jdp : nullptr, q, dq, t, v.phi, v.A, v.phi_t,
                          rates ? &v.A_dot : nullptr, rates ? &v.drift : nullptr);
    return;
  }
  Mat& G = w.G;
  surface_at(x, t, v.phi, G, v.phi_t);
  const bool varying = surface->varying_gradient();
  if (direct && (G.rows() != 1 || varying)) {  // the copies the kinds read
    Jp = Jf.topRows<3>();
    if (rates) Jdp = w.Jfd.topRows<3>();
  }
  if (G.rows() == 1 && direct)
    row_times(G, Jf.topRows<3>(), v.A);  // the same sums as on the copy J_p
  else if (G.rows() == 1)
    row_times(G, Jp, v.A);
  else
    v.A.noalias() = G * Jp;
  v.rates = rates;
  if (!rates) return;
  if (varying) {  // a G that varies with p: the kind's _rates
    if (moving) motion_at(t);
    const MotionAt motion{w.motion_d, w.motion_dd, w.motion_ddd};
    surface->rates(x, Jp, Jdp, *dq, G, moving ? &motion : nullptr, v);
    return;
  }
  if (G.rows() == 1 && direct)
    row_times(G, w.Jfd.topRows<3>(), v.A_dot);
  else if (G.rows() == 1)
    row_times(G, Jdp, v.A_dot);
  else
    v.A_dot.noalias() = G * Jdp;
  v.drift.noalias() = v.A_dot * (*dq);
  if (moving) {  // + ∂²h/∂t² (the kind's _h_tt; None at rest)
    motion_at(t);
    surface->h_tt(MotionAt{w.motion_d, w.motion_dd, w.motion_ddd}, w.htt);
    v.drift += w.htt;
  }
}

void Constraint::residual(const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const {
  residual_on(*residual_kin, false, q, t, phi, A, phi_t);
}

void Constraint::residual(Kinematics& kin, const Vec& q, double t, Vec& phi, Mat& A,
                          Vec& phi_t) const {
  residual_on(kin, true, q, t, phi, A, phi_t);
}

void Constraint::residual_on(Kinematics& kin, bool all_joints, const Vec& q, double t, Vec& phi,
                             Mat& A, Vec& phi_t) const {
  // FrameConstraint.residual: one computeFrameJacobian (or, all_joints, the joint Jacobians
  // and the frame's), then (G B) J_f for an offset point
  Mat6x& Jf = w.Jfd;  // (evaluate's J̇_f buffer: residual and evaluate never overlap)
  if (surface->whole_state()) {  // ExpressionConstraint.residual (other frames: their J too)
    if (all_joints || surface->other_frames()) {
      kin.configure(q, nullptr, false);
      kin.frame_jacobian(frame_id, Jf);
    } else {
      kin.compute_frame_jacobian(q, frame_id, Jf);
    }
    Vec3 x = kin.frame_translation(frame_id);
    if (has_offset) {
      const Vec3 r = kin.frame_rotation(frame_id) * p.local_point;
      w.P3.noalias() = point_transform(r) * Jf;
      w.Jp = w.P3;
      x += r;
    } else {
      w.Jp = Jf.topRows<3>();
    }
    surface->state_values(kin, x, w.Jp, nullptr, q, nullptr, t, phi, A, phi_t, nullptr, nullptr);
    return;
  }
  if (all_joints) {
    kin.configure(q, nullptr, false);
    kin.frame_jacobian(frame_id, Jf);
  } else {
    kin.compute_frame_jacobian(q, frame_id, Jf);
  }
  const Vec3 pf = kin.frame_translation(frame_id);
  Mat& G = w.Gr;
  if (has_offset) {
    const Vec3 r = kin.frame_rotation(frame_id) * p.local_point;
    surface_at(pf + r, t, phi, G, phi_t);
    A.noalias() = (G * point_transform(r)) * Jf;
    return;
  }
  surface_at(pf, t, phi, G, phi_t);
  if (G.rows() == 1)
    row_times(G, Jf.topRows<3>(), A);
  else
    A.noalias() = G * Jf.topRows<3>();
}

double Constraint::certified_step_squared(bool square) const {
  // ManifoldSolver._certified_step_squared
  const double L = p.curvature_bound;
  if (std::isnan(L) || !square) return -1.0;
  return L > 0 ? 0.2 * p.newton_tol / (std::sqrt(double(m)) * L) : Inf;
}

void Constraint::newton(const Vec& q0, double t, const Idx& idx, const char* what,
                        const Vec& where, Values* first, Root& root,
                        Kinematics* first_kin) const {
  // ManifoldSolver._newton: Newton / Gauss–Newton on φ(q, t) = 0 in q[idx], backtracking
  // (into root; the iterates are the scratch buffers w)
  Vec& q = w.q;
  q = q0;
  Vec &phi = w.phi, &phi_t = w.phi_t;
  Mat& A = w.A;
  root.phi_valid = true;
  if (first_kin != nullptr)
    residual(*first_kin, q, t, phi, A, phi_t);
  else
    residual(q, t, phi, A, phi_t);
  ++w.evaluations;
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
  for (int it = 0; it < p.newton_max_iter; ++it) {
    if (err <= p.newton_tol) break;
    // psi.py::_newton_step: −A2⁻¹ φ (square) or the least-norm −A2⁺ φ
    Vec& step = w.step;
    double step1 = 0.0;
    bool ok;
    if (single >= 0) {
      const double a = A(0, single);
      step1 = a != 0.0 ? -phi[0] / a : Inf;
      ok = std::isfinite(step1);
    } else {
      Mat& A2 = w.A2;
      A2.resize(m, idx.size());
      for (size_t j = 0; j < idx.size(); ++j) A2.col(j) = A.col(idx[j]);
      if (square) {
        Mat& inv = w.inv;
        ok = inverse_small(A2, inv);
        if (ok) {
          w.inv_phi.noalias() = inv * phi;
          step = -w.inv_phi;
        }
      } else {
        step = -A2.completeOrthogonalDecomposition().solve(phi);
        ok = true;
      }
      ok = ok && step.allFinite();
    }
    if (!ok)
      throw CoreError("SingularPartitionError",
                      p.name + ": A2 = ∂φ/∂q2 is singular during " + what + " at q = " +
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
      return;
    }
    double alpha = 1.0;
    Vec &trial = w.trial, &phi_trial = w.phi_trial, &phi_t_trial = w.phi_t_trial;
    Mat& A_trial = w.A_trial;
    double err_trial;
    while (true) {
      trial = q;
      if (single >= 0)
        trial[single] += alpha * step1;
      else
        for (size_t j = 0; j < idx.size(); ++j) trial[idx[j]] += alpha * step[j];
      residual(trial, t, phi_trial, A_trial, phi_t_trial);
      ++evaluations, ++w.evaluations;
      err_trial = norm(phi_trial);
      if (err_trial < err || err_trial <= p.newton_tol) break;
      alpha *= 0.5;
      if (alpha < 1e-4) break;
    }
    if (!(err_trial < err) && !(err_trial <= p.newton_tol)) break;
    q.swap(trial), phi.swap(phi_trial), A.swap(A_trial), phi_t.swap(phi_t_trial);
    err = err_trial;
  }
  if (err <= std::max(p.newton_tol, 1e-10) && std::isfinite(err)) {
    root.q = q, root.phi = phi, root.A = A, root.phi_t = phi_t;
    return;
  }
  throw CoreError("ProjectionError",
                  p.name + ": no solution for " + what + " at " + rounded(where, 6) + ", t = " +
                      fmt("%g", t) + ": ‖φ‖ = " + fmt("%.3g", err) + " after " +
                      std::to_string(evaluations) +
                      " evaluations (is the surface within reach from there?)");
}

void Constraint::psi_from_state(const Vec& q, double t, Vec& q_m, Values& at_q,
                                Values& at_q_m, Kinematics* at_q_kin) const {
  // ManifoldSolver.psi_from_state (its warm-start memory is not used by the closed loop)
  Root& root = w.root;
  newton(q, t, p.q2, "psi", q, &at_q, root, at_q_kin);
  q_m = root.q;
  if (root.phi_valid) {
    at_q_m.phi = root.phi, at_q_m.A = root.A, at_q_m.phi_t = root.phi_t;
  } else {
    residual(q_m, t, at_q_m.phi, at_q_m.A, at_q_m.phi_t);
    ++w.evaluations;
  }
}

Values Constraint::evaluate_at(const Vec& q, const Vec* dq, double t) const {
  const auto kin = residual_kin->copy();
  kin->configure(q, dq);
  return evaluate(*kin, q, dq, t, true);
}

VelocityMap Constraint::velocity_map(const Mat& A, const Vec& phi_t, const Vec& q) const {
  VelocityMap vm;
  velocity_map(A, phi_t, q, vm);
  return vm;
}

void Constraint::velocity_map(const Mat& A, const Vec& phi_t, const Vec& q,
                              VelocityMap& vm) const {
  // state.py::velocity_map: J = E1 − E2 A2⁻¹ A1, v = −E2 A2⁻¹ ∂φ/∂t
  const int n1 = n - m;
  vm.J.setZero(n, n1);
  for (int i = 0; i < n1; ++i) vm.J(p.q1[i], i) = 1.0;
  vm.v.setZero(n);
  const int k = single_q2();
  if (k >= 0) {
    const double a2 = A(0, k);
    const double cond = a2 != 0.0 ? std::sqrt(A.row(0).dot(A.row(0))) / std::abs(a2) : Inf;
    if (!(cond < p.max_condition))
      throw CoreError("SingularPartitionError",
                      p.name + ": A2 = ∂φ/∂q2 is ill-conditioned (condition number " +
                          fmt("%.3g", cond) + " ≥ " + fmt("%.3g", p.max_condition) + ") at q = " +
                          rounded(q, 4));
    const double inv = 1.0 / a2;
    for (int i = 0; i < n1; ++i) vm.J(k, i) = A(0, p.q1[i]) * -inv;
    vm.v[k] = -(inv * phi_t[0]);
    vm.inv.resize(1, 1);
    vm.inv(0, 0) = inv;
    vm.cond = cond;
    return;
  }
  Mat A2(m, m), A1(m, n1);
  for (int j = 0; j < m; ++j) A2.col(j) = A.col(p.q2[j]);
  for (int j = 0; j < n1; ++j) A1.col(j) = A.col(p.q1[j]);
  Mat inv;
  const bool ok = inverse_small(A2, inv);
  const double cond = ok ? condition(A, A2) : Inf;
  if (!(cond < p.max_condition))
    throw CoreError("SingularPartitionError",
                    p.name + ": A2 = ∂φ/∂q2 is ill-conditioned (condition number " +
                        fmt("%.3g", cond) + " ≥ " + fmt("%.3g", p.max_condition) + ") at q = " +
                        rounded(q, 4));
  const Mat JA = -(inv * A1);
  const Vec vv = -(inv * phi_t);
  for (int j = 0; j < m; ++j) {
    vm.J.row(p.q2[j]) = JA.row(j);
    vm.v[p.q2[j]] = vv[j];
  }
  vm.inv = inv;
  vm.cond = cond;
}

Mat Constraint::velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J) const {
  Mat Jd;
  velocity_map_rate(inv, A_dot, J, Jd);
  return Jd;
}

void Constraint::velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J,
                                   Mat& Jd) const {
  // state.py::velocity_map_rate: J̇ = −E2 A2⁻¹ Ȧ J (the product Ȧ J in the scratch w.row)
  Jd.setZero(J.rows(), J.cols());
  const int k = single_q2();
  if (k >= 0) {
    w.row.noalias() = A_dot.row(0) * J;
    Jd.row(k) = w.row * -inv(0, 0);
    return;
  }
  const Mat rows = -(inv * (A_dot * J));
  for (int j = 0; j < m; ++j) Jd.row(p.q2[j]) = rows.row(j);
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
  for (int j = 0; j < m; ++j) vd[p.q2[j]] = rows[j];
  return vd;
}

}  // namespace hfcore
