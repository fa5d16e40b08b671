// The plant part (plant.hpp): TruePlant's dynamics (the KKT solve, φ̈ + 2α φ̇ + β² φ = 0),
// its projection onto the true constraint, joint and surface friction, the disturbance.
#include "plant.hpp"

#include "numeric.hpp"

namespace hfcore {

namespace {

Vec neg_inverse_velocity(const std::optional<JointFrictionParams>& f) {
  // JointFriction.__init__: −1/v_s, v_s = 1 where v_s ≤ 0 (there F_s is 0)
  if (!f) return Vec();
  const Vec& v = f->stribeck_velocity;
  return -((v.array() > 0.0).select(v.array(), 1.0).inverse()).matrix();
}

int frame_or_none(const Kinematics& kin, const std::optional<TangentialFrictionParams>& tf) {
  if (!tf) return -1;
  const int id = kin.frame_id(tf->frame);
  if (id < 0) throw std::invalid_argument("the robot has no frame '" + tf->frame + "'");
  return id;
}

}  // namespace

Plant::Plant(std::shared_ptr<Constraint> c, std::shared_ptr<Kinematics> k,
             const PlantParams& params, const UnstructuredParams& unstructured,
             const std::optional<JointFrictionParams>& joint,
             const std::optional<TangentialFrictionParams>& surface, const Signal& d)
    : constraint(std::move(c)),
      kin(std::move(k)),
      dyn(kin->copy()),
      p(params),
      u(unstructured),
      friction(joint),
      tangential(surface),
      disturbance(d),
      n(kin->nv()),
      m(constraint->m),
      two_alpha(2.0 * params.baumgarte_alpha),
      beta_sq(params.baumgarte_beta * params.baumgarte_beta),
      has_stribeck(joint && (joint->stribeck_magnitude.array() != 0.0).any()),
      stick_slip(joint && joint->model == FrictionModel::stick_slip),
      neg_inv_vs(neg_inverse_velocity(joint)),
      breakaway(joint ? Vec(joint->coulomb + joint->stribeck_magnitude) : Vec()),
      tangential_frame(frame_or_none(*kin, surface)),
      tangential_offset(surface && surface->local_point.cwiseAbs().maxCoeff() != 0.0),
      tangential_constant_normal(!surface || surface->normal.size() == 3),
      tangential_n(surface && surface->normal.size() == 3 ? Vec3(surface->normal)
                                                          : Vec3::Zero()) {
  if (joint && (joint->viscous.size() != n || joint->coulomb.size() != n ||
                joint->stribeck_magnitude.size() != n || joint->stribeck_velocity.size() != n))
    throw std::invalid_argument("friction: each coefficient needs one entry per joint");
  if (surface && surface->normal.size() != 0 && surface->normal.size() != 3)
    throw std::invalid_argument("tangential friction: normal must have 3 entries or none");
  if (disturbance.size != 0 && disturbance.size != n)
    throw std::invalid_argument("the disturbance signal needs one entry per joint");
}

Vec Plant::friction_torque(const Vec& dq) const {
  Vec f;
  friction_torque(dq, f);
  return f;
}

void Plant::friction_torque(const Vec& dq, Vec& f) const {
  // friction.py::JointFriction.torque (model "sign")
  f.resize(n);
  std::vector<char>& stuck = w.stuck;
  stuck.assign(n, 0);
  if (stick_slip) {
    sticking(dq, w.held);
    for (int i : w.held) stuck[i] = 1;
  }
  for (int i = 0; i < n; ++i) {
    const double sg = stuck[i] ? 0.0 : sign(dq[i]);
    double fi = friction->viscous[i] * dq[i];
    fi += friction->coulomb[i] * sg;
    if (has_stribeck) {
      double e = std::abs(dq[i]);
      e *= neg_inv_vs[i];
      e = std::exp(e);
      e *= friction->stribeck_magnitude[i];
      e *= sg;
      fi += e;
    }
    f[i] = fi;
  }
}

Idx Plant::sticking(const Vec& dq) const {
  Idx out;
  sticking(dq, out);
  return out;
}

void Plant::sticking(const Vec& dq, Idx& out) const {
  // JointFriction.sticking: |q̇_i| < v_th with dry friction (stick_slip only)
  out.clear();
  if (!stick_slip) return;
  for (int i = 0; i < n; ++i)
    if (std::abs(dq[i]) < friction->stick_velocity && breakaway[i] > 0) out.push_back(i);
}

Mat Plant::mass_matrix(const Vec& q) {  // TruePlant.mass_matrix: symmetric, scaled
  Mat M = dyn->mass_matrix(q);
  if (u.mass != 0.0) M *= 1.0 + u.mass;
  return M;
}

namespace {

// Gram–Schmidt, twice for each vector (orthogonal to round-off), of the k ≤ 3 rows of V
// (k × L, row-major) into orthonormal rows qᵢ: row j was Σ_{i ≤ j} R(i, j) qᵢ (R k×k upper
// triangular); false on a zero vector.
bool orthonormalise(double* V, int k, int L, Eigen::Matrix3d& R) {
  R.setZero();
  for (int j = 0; j < k; ++j) {
    double* v = V + j * L;
    for (int pass = 0; pass < 2; ++pass) {
      for (int i = 0; i < j; ++i) {
        const double* q = V + i * L;
        double r = 0.0;
        for (int l = 0; l < L; ++l) r += q[l] * v[l];
        for (int l = 0; l < L; ++l) v[l] -= r * q[l];
        R(i, j) += r;
      }
    }
    double norm2 = 0.0;
    for (int l = 0; l < L; ++l) norm2 += v[l] * v[l];
    if (!(norm2 > 0.0)) return false;
    R(j, j) = std::sqrt(norm2);
    for (int l = 0; l < L; ++l) v[l] /= R(j, j);
  }
  return true;
}

// The one normal (m = 1) N₀ᵀ = (J_pᵀ)⁺ aᵀ when J_p has full rank k = min(n, 3) far above
// dgelss's cut, by an orthogonalisation of k vectors (no SVD, no heap). Π R_ii = Π σᵢ, so
// σ_k / σ₁ ≥ Π R_ii / ‖J_p‖_F^k > 1e-9: the 1e-12 σ₁ cut drops nothing and N₀ is the unique
// least-squares solution (n ≥ 3: the rows of J_p, J_pᵀ = Q R, N₀ᵀ = R⁻¹ Qᵀ aᵀ) or the
// minimum-norm one of a full row rank J_pᵀ (n < 3: its columns, J_p = Q R, N₀ᵀ = Q R⁻ᵀ aᵀ) —
// the SVD's N₀ to round-off. False: rank-deficient or near it (a singular arm), or n > 64.
bool full_rank_normal(const Mat& Jp, const Mat& A, Vec3& n0) {
  const int n = int(Jp.cols());
  const int k = n < 3 ? n : 3;
  const int L = n < 3 ? 3 : n;
  constexpr int max_n = 64;
  if (n > max_n) return false;
  double V[3 * max_n];
  const double* J = Jp.data();  // column-major 3 × n
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < 3; ++r) (n < 3 ? V[c * 3 + r] : V[r * n + c]) = J[3 * c + r];
  Eigen::Matrix3d R;
  if (!orthonormalise(V, k, L, R)) return false;
  double det = 1.0;
  for (int i = 0; i < k; ++i) det *= R(i, i);
  if (!(det > 1e-9 * std::pow(Jp.norm(), k))) return false;
  Vec3 y = Vec3::Zero();
  if (n < 3) {  // Rᵀ y = aᵀ, N₀ᵀ = Σ yᵢ qᵢ
    for (int i = 0; i < k; ++i) {
      double s = A(0, i);
      for (int j = 0; j < i; ++j) s -= R(j, i) * y[j];
      y[i] = s / R(i, i);
    }
    n0.setZero();
    for (int i = 0; i < k; ++i) n0 += y[i] * Eigen::Map<const Vec3>(V + 3 * i);
    return true;
  }
  for (int i = 0; i < 3; ++i) {  // yᵢ = qᵢ · aᵀ, then R N₀ᵀ = y
    double s = 0.0;
    for (int l = 0; l < n; ++l) s += V[i * n + l] * A(0, l);
    y[i] = s;
  }
  for (int i = 2; i >= 0; --i) {
    double s = y[i];
    for (int j = i + 1; j < 3; ++j) s -= R(i, j) * n0[j];
    n0[i] = s / R(i, i);
  }
  return true;
}

// friction.py::TangentialFriction._normal_part without a constant normal: N = A J_p⁺
// (cartesian_normals: the minimum-norm least-squares N of N J_p = A, singular values of J_p
// ≤ 1e-12 σ₁ dropped as LAPACK dgelss does), then N₀ (N₀ᵀṗ)/‖N₀‖² (m = 1) or N⁺ (N ṗ)
// (np.linalg.pinv). One normal of a full-rank J_p: full_rank_normal. Otherwise J_pᵀ Nᵀ = Aᵀ
// is first brought to 3 equations: for n > 3, J_pᵀ = Q R (Householder, R 3×3 with J_p's
// singular values) and R Nᵀ = (Qᵀ Aᵀ)₁‥₃; for n ≤ 3, J_pᵀ padded with zero rows (zero
// singular values, dropped by the cut; the same minimum-norm solution). So the SVD is of a
// fixed-size 3×3 matrix: no heap, no QR preconditioner.
Vec3 normal_part(const Mat& Jp, const Mat& A, const Vec3& pdot) {
  const Eigen::Index n = Jp.cols();
  if (Vec3 n0; A.rows() == 1 && full_rank_normal(Jp, A, n0)) {
    const double norm2 = n0.dot(n0);
    return norm2 > 0 ? Vec3(n0 * (n0.dot(pdot) / norm2)) : Vec3::Zero();
  }
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  Mat b = Mat::Zero(3, A.rows());
  if (n <= 3) {
    R.topRows(n) = Jp.transpose();
    b.topRows(n) = A.transpose();
  } else {
    const Eigen::HouseholderQR<Mat> qr(Jp.transpose());
    R = qr.matrixQR().topRows<3>().triangularView<Eigen::Upper>();
    b = (qr.householderQ().transpose() * A.transpose()).topRows(3);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  svd.setThreshold(1e-12);
  const Mat N = svd.solve(b).transpose();  // m × 3
  if (N.rows() > 1) {
    Eigen::JacobiSVD<Mat> nsvd(N, Eigen::ComputeThinU | Eigen::ComputeThinV);
    nsvd.setThreshold(1e-15);
    return nsvd.solve(Vec(N * pdot));
  }
  const Vec3 n0 = N.row(0).transpose();
  const double norm2 = n0.dot(n0);
  return norm2 > 0 ? Vec3(n0 * (n0.dot(pdot) / norm2)) : Vec3::Zero();
}

}  // namespace

Vec Plant::tangential_torque(const Vec& dq, const Mat* A) {
  Vec f;
  tangential_torque(dq, A, f);
  return f;
}

void Plant::tangential_torque(const Vec& dq, const Mat* A, Vec& f) {
  // friction.py::TangentialFriction.torque with a constant normal (a plane)
  const Mat6x& Jf = kin->frame_jacobian_ref(tangential_frame);
  Mat& Jp = w.Jp;
  if (!tangential_offset) {
    Jp = Jf.topRows<3>();
  } else {
    const Vec3 r = kin->frame_rotation(tangential_frame) * tangential->local_point;
    w.P3.noalias() = Jf.topRows<3>() - skew(r) * Jf.bottomRows<3>();
    Jp = w.P3;
  }
  const Vec3 pdot = Jp * dq;
  const Vec3 pn = tangential_constant_normal ? Vec3(tangential_n * tangential_n.dot(pdot))
                                             : normal_part(Jp, *A, pdot);
  const Vec3 w = tangential->direction == SurfaceDirection::normal ? pn : Vec3(pdot - pn);
  const double nw = std::sqrt(w.dot(w));
  const double band = tangential->coulomb_band;
  const double denom = nw > band ? nw : band;  // max(‖w‖, ε)
  const double gain = tangential->viscous + (denom > 0.0 ? tangential->coulomb / denom : 0.0);
  f.noalias() = Jp.transpose() * (gain * w);
}

Vec Plant::external_forces(const Vec& q, const Vec& dq, double t, const Mat* A) {
  Vec f;
  external_forces(q, dq, t, A, f);
  return f;
}

void Plant::external_forces(const Vec& q, const Vec& dq, double t, const Mat* A, Vec& f) {
  // TruePlant.external_forces: friction + surface friction + disturbance
  (void)q;
  bool any = false;
  if (friction) {
    friction_torque(dq, f);
    any = true;
  }
  if (tangential) {
    Vec& ft = w.ft;
    tangential_torque(dq, A, ft);
    if (any)
      f += ft;
    else
      f = ft;
    any = true;
  }
  if (disturbance.size > 0) {
    Vec& d = w.d;
    if (t != w.d_t) {  // memoised per t (RK4's two mid-step calls)
      disturbance.value(t, d, w.d1, w.d2);
      w.d_t = t;
    }
    if (any)
      f = d + f;
    else
      f = d;
    any = true;
  }
  if (!any) f.setZero(n);
}

Vec Plant::external_forces_at(const Vec& q, const Vec& dq, double t) {
  kin->configure(q, &dq);
  if (tangential_constant_normal) return external_forces(q, dq, t);
  const Values values = constraint->evaluate(*kin, q, &dq, t, false);
  return external_forces(q, dq, t, &values.A);
}

Vec Plant::bias(const Vec& q, const Vec& dq) {
  Vec b;
  bias(q, dq, b);
  return b;
}

void Plant::bias(const Vec& q, const Vec& dq, Vec& b) {  // TruePlant._bias
  scaled_bias(dyn->nonlinear_effects(q, dq), q, b);
}

void Plant::scaled_bias(const Vec& nle, const Vec& q, Vec& b) {
  if (u.coriolis == u.gravity) {
    if (u.coriolis != 0.0)
      b = (1.0 + u.coriolis) * nle;
    else
      b = nle;
    return;
  }
  const Vec& g = dyn->gravity(q);
  b = (1.0 + u.coriolis) * (nle - g) + (1.0 + u.gravity) * g;
}

PlantSolution Plant::solve(double t, const Vec& q, const Vec& dq, const Vec& tau) {
  PlantSolution sol;
  solve(t, q, dq, tau, sol);
  return sol;
}

void Plant::solve(double t, const Vec& q, const Vec& dq, const Vec& tau, PlantSolution& sol) {
  // TruePlant.solve (the "kkt" solver; _solve_single for m = 1), into sol; the intermediate
  // vectors in the scratch buffers w (the same expressions, no allocation)
  // (kin's one pass: the kinematics with rates, M and C q̇ + g)
  kin->configure_dynamics(q, dq);
  Values& values = w.values;
  constraint->evaluate(*kin, q, &dq, t, true, values);
  Vec &extra = w.extra, &b0 = w.b0;
  external_forces(q, dq, t, &values.A, extra);
  scaled_bias(kin->nle(), q, b0);
  Idx& stuck = w.held;
  sticking(dq, stuck);
  if (!stuck.empty()) {  // TruePlant._solve_stuck (mass_matrix into the workspace)
    sol.phi = values.phi;
    w.phi_dot = values.A * dq + values.phi_t;
    w.gamma = -values.drift - two_alpha * w.phi_dot - beta_sq * values.phi;
    Mat& M = w.M_full;
    M = kin->mass_upper();
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    if (u.mass != 0.0) M *= 1.0 + u.mass;
    w.rhs_b = tau - b0 - extra;
    solve_sticking(M, w.rhs_b, values.A, w.gamma, dq, stuck, breakaway, p.stiction_alpha,
                   p.stiction_release, sol.ddq, sol.lam, w.sticking);
    return;
  }
  const Mat& M_upper = kin->mass_upper();  // the upper triangle (all that Cholesky reads)
  Cholesky& chol = w.chol;
  bool ok;
  if (u.mass != 0.0) {
    Mat& M = w.M;
    M = M_upper;
    M *= 1.0 + u.mass;
    ok = chol.compute(M);
  } else {
    ok = chol.compute(M_upper);
  }
  if (!ok)
    throw CoreError("LinAlgError",
                    "the true mass matrix is not positive definite at q = " + rounded(q, 17));
  const Mat& A = values.A;
  sol.phi = values.phi;
  Vec& rhs_b = w.rhs_b;
  rhs_b = tau - b0 - extra;
  Vec& b = w.b;
  b = rhs_b;
  chol.solve_in_place(b);  // M⁻¹ (τ − C q̇ − g − F)
  if (m == 1) {
    Vec& a = w.a;
    a = A.row(0).transpose();
    const double phi_dot = a.dot(dq) + values.phi_t[0];
    const double gamma = -values.drift[0] - two_alpha * phi_dot - beta_sq * values.phi[0];
    Vec& x_a = w.x_a;
    x_a = a;
    chol.solve_in_place(x_a);  // M⁻¹ aᵀ
    const double lam = (gamma - a.dot(b)) / a.dot(x_a);
    sol.ddq = b + x_a * lam;
    sol.lam.resize(1);
    sol.lam[0] = lam;
    return;
  }
  Vec &phi_dot = w.phi_dot, &gamma = w.gamma, &r = w.r;
  w.Adq.noalias() = A * dq;
  phi_dot = w.Adq + values.phi_t;
  gamma = -values.drift - two_alpha * phi_dot - beta_sq * values.phi;
  Mat& XA = w.XA;
  XA = A.transpose();
  for (Eigen::Index k = 0; k < XA.cols(); ++k) chol.solve_in_place(XA.col(k).data());  // M⁻¹ Aᵀ
  Mat& S = w.S;
  S.noalias() = A * XA;
  r.noalias() = gamma - A * b;
  sol.lam = solve_spd(S, r);
  sol.ddq.noalias() = b + XA * sol.lam;
}

void Plant::project(Vec& q, Vec& dq, double t) {
  // TruePlant.project: q onto φ(·, t) = 0 (least-norm Gauss–Newton), then q̇ ← q̇ − A⁺(A q̇ + φ_t)
  Values& values = w.pv;
  auto static_values = [&](const Vec& qq) {  // TruePlant._static_values (into values)
    kin->configure(qq, nullptr, false);
    constraint->evaluate(*kin, qq, nullptr, t, false, values);
  };
  static_values(q);
  double err = max_abs(values.phi);
  // err ≤ projection_one_step (the usual case after a step): one Gauss–Newton step, always (the move
  // −A⁺φ is continuous in φ); above it, steps until err ≤ projection_tol
  if (m == 1 && err <= p.projection_one_step) {  // scalar A Aᵀ
    Vec& a = w.pa;
    a = values.A.row(0).transpose();
    const double aa = a.dot(a);
    q -= a * (values.phi[0] / aa);
    const double r = a.dot(dq) + values.phi_t[0];
    dq = dq - a * (r / aa);
    return;
  }
  auto gn_step = [&]() {
    const Mat& A = values.A;
    q -= A.transpose() * solve_spd(A * A.transpose(), values.phi);
  };
  if (err <= p.projection_one_step) {
    gn_step();
  } else {
    for (int i = 0; i < p.projection_iterations; ++i) {
      if (!(err > p.projection_tol)) break;
      gn_step();
      static_values(q);
      err = max_abs(values.phi);
    }
    if (err > p.projection_tol)
      throw CoreError("ProjectionError",
                      constraint->p.name + ": projection onto the true constraint did not " +
                          "converge at t = " + fmt("%g", t) + ": |φ| = " + fmt("%.3g", err) +
                          " after " + std::to_string(p.projection_iterations) +
                          " Gauss-Newton steps");
  }
  const Mat& A = values.A;
  const Vec r = A * dq + values.phi_t;
  dq = dq - A.transpose() * solve_spd(A * A.transpose(), r);
}
}  // namespace hfcore
