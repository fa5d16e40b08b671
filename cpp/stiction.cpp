// Stiction (plant.hpp): the held joints' solve of stiction.py, with the break-away test and
// the release of a held joint when the free joints cannot hold the constraint.
#include "plant.hpp"

#include "numeric.hpp"

namespace hfcore {

namespace {


// stiction.py::_cholesky_solve: M⁻¹ rhs by Cholesky (of M's upper triangle, as LAPACK dposv)
Mat cholesky_solve(const Mat& M, const Mat& rhs) {
  const Eigen::LLT<Mat, Eigen::Upper> llt(M);
  if (llt.info() != Eigen::Success) throw CoreError("LinAlgError", "Matrix is not positive definite");
  return llt.solve(rhs);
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
                    Idx held, const Vec& breakaway, double alpha, double release, Vec& ddq,
                    Vec& lam) {
  const Eigen::Index n = M.rows(), m = A.rows();
  Vec applied = Vec::Zero(n);
  const double scale = m ? extreme_eigenvalues(A * cholesky_solve(M, A.transpose())).second : 0.0;
  while (true) {
    Idx free;
    for (int i = 0; i < n; ++i)
      if (std::find(held.begin(), held.end(), i) == held.end()) free.push_back(i);
    const Eigen::Index nf = free.size(), ns = held.size();
    const Vec r = b + applied;
    ddq = Vec::Zero(n);
    Vec ddq_s(ns);
    Mat A_f(m, nf), A_s(m, ns);
    for (Eigen::Index k = 0; k < ns; ++k) {
      ddq_s[k] = -2.0 * alpha * dq[held[k]];
      ddq[held[k]] = ddq_s[k];
      A_s.col(k) = A.col(held[k]);
    }
    for (Eigen::Index j = 0; j < nf; ++j) A_f.col(j) = A.col(free[j]);
    Mat S_r = Mat::Zero(m, m), X;
    if (nf) {
      Mat M_ff(nf, nf), M_fs(nf, ns), rhs(nf, 1 + m);
      Vec r_f(nf);
      for (Eigen::Index j = 0; j < nf; ++j) {
        r_f[j] = r[free[j]];
        for (Eigen::Index l = 0; l < nf; ++l) M_ff(j, l) = M(free[j], free[l]);
        for (Eigen::Index k = 0; k < ns; ++k) M_fs(j, k) = M(free[j], held[k]);
      }
      rhs.col(0) = r_f - M_fs * ddq_s;
      rhs.rightCols(m) = A_f.transpose();
      X = cholesky_solve(M_ff, rhs);  // M_ff⁻¹ [r_f − M_fs q̈_s, A_fᵀ]
      S_r = A_f * X.rightCols(m);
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
    lam = Vec::Zero(m);
    if (m) {
      const Vec e = gamma - A_s * ddq_s - A_f * X.col(0);
      if (m == 1)
        lam = e / S_r(0, 0);
      else
        lam = cholesky_solve(S_r, e).col(0);
    }
    if (nf) {
      const Vec x = X.col(0) + X.rightCols(m) * lam;
      for (Eigen::Index j = 0; j < nf; ++j) ddq[free[j]] = x[j];
    }
    Idx keep;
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
    held = keep;
  }
}


}  // namespace hfcore
