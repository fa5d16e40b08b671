// Stiction (plant.hpp): the held joints' solve of stiction.py, with the break-away test and
// the release of a held joint when the free joints cannot hold the constraint.
#include "plant.hpp"

#include "numeric.hpp"

namespace hfcore {

namespace {


// stiction.py::_cholesky_solve: M⁻¹ rhs by Cholesky (of M's upper triangle, as LAPACK dposv),
// into out (the factorisation's storage is the workspace's: no allocation once sized)
void cholesky_solve(Eigen::LLT<Mat, Eigen::Upper>& llt, const Mat& M, const Mat& rhs, Mat& out) {
  llt.compute(M);
  if (llt.info() != Eigen::Success) throw CoreError("LinAlgError", "Matrix is not positive definite");
  out = llt.solve(rhs);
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
  // the same expressions as stiction.py, their temporaries the workspace's (w)
  const Eigen::Index n = M.rows(), m = A.rows();
  Vec& applied = w.applied;
  applied.setZero(n);
  double scale = 0.0;
  if (m) {
    w.At = A.transpose();
    cholesky_solve(w.llt_M, M, w.At, w.MinvAt);
    w.S.noalias() = A * w.MinvAt;
    scale = extreme_eigenvalues(w.S).second;
  }
  Idx &free = w.free, &keep = w.keep;
  while (true) {
    free.clear();
    for (int i = 0; i < n; ++i)
      if (std::find(held.begin(), held.end(), i) == held.end()) free.push_back(i);
    const Eigen::Index nf = free.size(), ns = held.size();
    Vec& r = w.r;
    r = b + applied;
    ddq.setZero(n);
    Vec& ddq_s = w.ddq_s;
    Mat &A_f = w.A_f, &A_s = w.A_s, &S_r = w.S_r, &X = w.X;
    ddq_s.resize(ns);
    A_f.resize(m, nf), A_s.resize(m, ns);
    for (Eigen::Index k = 0; k < ns; ++k) {
      ddq_s[k] = -2.0 * alpha * dq[held[k]];
      ddq[held[k]] = ddq_s[k];
      A_s.col(k) = A.col(held[k]);
    }
    for (Eigen::Index j = 0; j < nf; ++j) A_f.col(j) = A.col(free[j]);
    S_r.setZero(m, m);
    if (nf) {
      Mat &M_ff = w.M_ff, &M_fs = w.M_fs, &rhs = w.rhs;
      Vec& r_f = w.r_f;
      M_ff.resize(nf, nf), M_fs.resize(nf, ns), rhs.resize(nf, 1 + m), r_f.resize(nf);
      for (Eigen::Index j = 0; j < nf; ++j) {
        r_f[j] = r[free[j]];
        for (Eigen::Index l = 0; l < nf; ++l) M_ff(j, l) = M(free[j], free[l]);
        for (Eigen::Index k = 0; k < ns; ++k) M_fs(j, k) = M(free[j], held[k]);
      }
      rhs.col(0) = r_f - M_fs * ddq_s;
      rhs.rightCols(m) = A_f.transpose();
      cholesky_solve(w.llt_ff, M_ff, rhs, X);  // M_ff⁻¹ [r_f − M_fs q̈_s, A_fᵀ]
      S_r = A_f * X.rightCols(m);
    } else {
      X.resize(0, 1 + m);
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
    if (m) {
      Vec& e = w.e;
      e = gamma - A_s * ddq_s - A_f * X.col(0);
      if (m == 1) {
        lam = e / S_r(0, 0);
      } else {
        w.e_mat = e;
        cholesky_solve(w.llt_S, S_r, w.e_mat, w.lam_mat);
        lam = w.lam_mat.col(0);
      }
    }
    if (nf) {
      Vec& x = w.x;
      x = X.col(0) + X.rightCols(m) * lam;
      for (Eigen::Index j = 0; j < nf; ++j) ddq[free[j]] = x[j];
    }
    keep.clear();
    bool slipped = false;
    for (Eigen::Index k = 0; k < ns; ++k) {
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
