// Stiction (plant.hpp): the held joints' solve of stiction.py, with the break-away test and
// the release of a held joint when the free joints cannot hold the constraint.
#include "plant.hpp"

#include "numeric.hpp"

namespace hfcore {

namespace {


// stiction.py::_cholesky_solve's factorisation (of the upper triangle of M[P, P], P: all of M
// when null), or its LinAlgError
void factor(Cholesky& chol, const Mat& M, const Idx* P) {
  const bool ok = P ? chol.compute(M, *P) : chol.compute(M);
  if (!ok) throw CoreError("LinAlgError", "Matrix is not positive definite");
}

// stiction.py::_extreme_eigenvalues: (λ_min, λ_max) of a small symmetric S (its lower triangle):
// the entry (m = 1), λ_max = (a + d)/2 + √(((a − d)/2)² + c²) and λ_min = det / λ_max (m = 2),
// a symmetric eigen-solver beyond
std::pair<double, double> extreme_eigenvalues(const Mat& S) {
  const Eigen::Index m = S.rows();
  if (m == 1) return {S(0, 0), S(0, 0)};
  if (m == 2) {
    const double a = S(0, 0), c = S(1, 0), d = S(1, 1);
    const double half = 0.5 * (a - d);
    const double big = 0.5 * (a + d) + std::sqrt(half * half + c * c);
    return {big > 0.0 ? (a * d - c * c) / big : 0.0, big};
  }
  const Vec w = Eigen::SelfAdjointEigenSolver<Mat>(S, Eigen::EigenvaluesOnly).eigenvalues();
  return {w[0], w[m - 1]};
}
}  // namespace


// stiction.py::solve_sticking: (q̈, λ) with the held joints' q̈_s = −2α q̇_s given and the free
// joints f solving M_ff q̈_f = r_f − M_fs q̈_s + A_fᵀλ, A_f q̈_f = γ − A_s q̈_s; a held joint whose
// stiction torque f_s = (M q̈ − r − Aᵀλ)_s exceeds the break-away level slips, and one is
// released while λ_min(A_f M_ff⁻¹ A_fᵀ) ≤ release · λ_max(A M⁻¹ Aᵀ) (stiction.py::RELEASE)
void solve_sticking(const Mat& M, const Vec& b, const Mat& A, const Vec& gamma, const Vec& dq,
                    Idx& held, const Vec& breakaway, double alpha, double release, Vec& ddq,
                    Vec& lam, StickingWork& w) {
  // the same expressions as stiction.py, as loops over the index sets into the workspace (w):
  // M_ff is factored in place of M (Cholesky::compute(M, free)), no block is copied
  const int n = int(M.rows()), m = int(A.rows());
  Vec& applied = w.applied;
  applied.setZero(n);
  double scale = 0.0;
  if (m) {  // λ_max(A M⁻¹ Aᵀ)
    factor(w.chol_M, M, nullptr);
    Mat& X = w.MinvAt;
    X = A.transpose();
    for (int k = 0; k < m; ++k) w.chol_M.solve_in_place(X.col(k).data());
    w.S.resize(m, m);
    for (int k = 0; k < m; ++k)
      for (int l = 0; l < m; ++l) w.S(k, l) = A.row(k).dot(X.col(l));
    scale = extreme_eigenvalues(w.S).second;
  }
  Idx &free = w.free, &keep = w.keep;
  std::vector<char>& is_held = w.is_held;
  while (true) {
    is_held.assign(n, 0);
    for (const int i : held) is_held[i] = 1;
    free.clear();
    for (int i = 0; i < n; ++i)
      if (!is_held[i]) free.push_back(i);
    const int nf = int(free.size()), ns = int(held.size());
    Vec& r = w.r;
    r = b + applied;
    ddq.setZero(n);
    Vec& ddq_s = w.ddq_s;
    ddq_s.resize(ns);
    for (int k = 0; k < ns; ++k) {
      ddq_s[k] = -2.0 * alpha * dq[held[k]];
      ddq[held[k]] = ddq_s[k];
    }
    Mat &S_r = w.S_r, &X = w.X;
    S_r.setZero(m, m);
    X.resize(nf, 1 + m);
    if (nf) {  // X = M_ff⁻¹ [r_f − M_fs q̈_s, A_fᵀ], S_r = A_f X_A
      for (int j = 0; j < nf; ++j) {
        double mq = 0.0;
        for (int k = 0; k < ns; ++k) mq += M(free[j], held[k]) * ddq_s[k];
        X(j, 0) = r[free[j]] - mq;
        for (int k = 0; k < m; ++k) X(j, 1 + k) = A(k, free[j]);
      }
      factor(w.chol_ff, M, &free);
      for (int c = 0; c <= m; ++c) w.chol_ff.solve_in_place(X.col(c).data());
      for (int k = 0; k < m; ++k)
        for (int l = 0; l < m; ++l) {
          double s = 0.0;
          for (int j = 0; j < nf; ++j) s += A(k, free[j]) * X(j, 1 + l);
          S_r(k, l) = s;
        }
    }
    if (m && ns && !(nf && extreme_eigenvalues(S_r).first > release * scale)) {
      // release the held joint that moves the contact most along the normals
      size_t best = 0;
      double best_norm = -1.0;
      for (size_t k = 0; k < held.size(); ++k) {
        const double nrm = A.col(held[k]).norm();
        if (nrm > best_norm) best_norm = nrm, best = k;
      }
      held.erase(held.begin() + best);
      continue;
    }
    lam.setZero(m);
    if (m) {  // λ = S_r⁻¹ (γ − A_s q̈_s − A_f X_r)
      for (int k = 0; k < m; ++k) {
        double as = 0.0, af = 0.0;
        for (int s = 0; s < ns; ++s) as += A(k, held[s]) * ddq_s[s];
        for (int j = 0; j < nf; ++j) af += A(k, free[j]) * X(j, 0);
        lam[k] = gamma[k] - as - af;
      }
      if (m == 1) {
        lam[0] /= S_r(0, 0);
      } else {
        factor(w.chol_S, S_r, nullptr);
        w.chol_S.solve_in_place(lam);
      }
    }
    for (int j = 0; j < nf; ++j) {  // q̈_f = X_r + X_A λ
      double xa = 0.0;
      for (int k = 0; k < m; ++k) xa += X(j, 1 + k) * lam[k];
      ddq[free[j]] = X(j, 0) + xa;
    }
    keep.clear();
    bool slipped = false;
    for (int k = 0; k < ns; ++k) {
      const int i = held[k];
      const double f = M.row(i).dot(ddq) - r[i] - A.col(i).dot(lam);
      if (std::abs(f) > breakaway[i]) {  // slips: friction gives its most, along the stiction
        applied[i] += breakaway[i] * sign(f);
        slipped = true;
      } else {
        keep.push_back(i);
      }
    }
    if (!slipped) return;
    held.swap(keep);
  }
}


}  // namespace hfcore
