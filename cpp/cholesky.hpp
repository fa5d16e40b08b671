// A small dense Cholesky factorisation M_PP = L Lᵀ of a principal block of a symmetric positive
// definite M (its upper triangle read, as LAPACK dposv reads it) and its solves, for the
// plant's n ≤ a few dozen: no blocking, no run-time dispatch, and no allocation once sized
// (plant.cpp, stiction.cpp).
#pragma once

#include "common.hpp"

namespace hfcore {

class Cholesky {
 public:
  // L of M[P, P] (P: the rows/columns, in order; all of M when ``all``); false when M[P, P]
  // is not positive definite (a pivot ≤ 0 or NaN)
  bool compute(const Mat& M, const Idx& P) { return factor(M, P.data(), int(P.size())); }
  bool compute(const Mat& M) { return factor(M, nullptr, int(M.rows())); }
  int size() const { return k_; }
  // x ← M[P, P]⁻¹ x in place (x: k entries, contiguous)
  void solve_in_place(double* x) const {
    const double* L = L_.data();
    for (int i = 0; i < k_; ++i) {  // L y = x
      double s = x[i];
      const double* Li = L + i * k_;
      for (int p = 0; p < i; ++p) s -= Li[p] * x[p];
      x[i] = s / Li[i];
    }
    for (int i = k_ - 1; i >= 0; --i) {  // Lᵀ z = y
      double s = x[i];
      for (int p = i + 1; p < k_; ++p) s -= L[p * k_ + i] * x[p];
      x[i] = s / L[i * k_ + i];
    }
  }
  void solve_in_place(Vec& x) const { solve_in_place(x.data()); }

 private:
  bool factor(const Mat& M, const int* P, int k) {
    k_ = k;
    L_.resize(size_t(k) * size_t(k));  // row-major lower triangle (row i: L_i0 … L_ii)
    double* L = L_.data();
    for (int j = 0; j < k; ++j) {
      const int pj = P ? P[j] : j;
      double* Lj = L + j * k;
      double d = M(pj, pj);
      for (int p = 0; p < j; ++p) d -= Lj[p] * Lj[p];
      if (!(d > 0.0)) return false;
      const double ljj = std::sqrt(d);
      Lj[j] = ljj;
      for (int i = j + 1; i < k; ++i) {
        const int pi = P ? P[i] : i;
        double* Li = L + i * k;
        double s = pj < pi ? M(pj, pi) : M(pi, pj);  // the upper triangle
        for (int p = 0; p < j; ++p) s -= Li[p] * Lj[p];
        Li[j] = s / ljj;
      }
    }
    return true;
  }
  int k_ = 0;
  std::vector<double> L_;
};

}  // namespace hfcore
