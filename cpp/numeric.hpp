// The small numerical helpers the parts share (inline: each part's translation unit keeps its
// own copy, and the hot path calls them without a jump): the Python helper each mirrors is
// named beside it.
#pragma once

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "common.hpp"

namespace hfcore {

inline bool finite(const Vec& x) {  // closed_loop._finite
  return x.allFinite();
}

inline double max_abs(const Vec& x) {  // closed_loop._max_abs / plant._max_abs (NaN if an entry is NaN)
  double out = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double a = std::abs(x[i]);
    if (std::isnan(a)) return NaN;
    out = std::max(out, a);
  }
  return out;
}

inline double sign(double x) { return double(x > 0.0) - double(x < 0.0); }  // np.sign, sign(0) = 0

inline double coulomb_column(double dq, double band) {
  // parameters.py::coulomb_columns / coulomb_column: sign(q̇) for ε = 0, sat(q̇/ε) =
  // clip(q̇/ε, −1, 1) for ε > 0 (a division and a clip: the same bits as NumPy's)
  if (!(band > 0.0)) return sign(dq);
  const double x = dq / band;
  return x < -1.0 ? -1.0 : x > 1.0 ? 1.0 : x;
}

inline std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

inline std::string rounded(const Vec& q, int digits) {  // np.round(q, digits).tolist()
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

inline std::string py_list(const Vec3& x) {  // np.ndarray.tolist() printed by Python: repr per entry
  std::string out = "[";
  for (int i = 0; i < 3; ++i) {
    if (i) out += ", ";
    char buf[64];
    for (int p = 1; p <= 17; ++p) {  // the shortest repr that reads back as x (float.__repr__)
      std::snprintf(buf, sizeof buf, "%.*g", p, x[i]);
      if (std::strtod(buf, nullptr) == x[i]) break;
    }
    std::string r = buf;
    const double a = std::abs(x[i]);
    if (std::isfinite(x[i]) && (a == 0.0 || (a >= 1e-4 && a < 1e16)) &&
        r.find('e') != std::string::npos) {  // repr is positional there, %g may not be
      std::snprintf(buf, sizeof buf, "%.17f", x[i]);
      r = buf;
      while (r.back() == '0') r.pop_back();
      for (int p = 1; p <= 17; ++p) {  // shortest positional round trip
        std::snprintf(buf, sizeof buf, "%.*f", p, x[i]);
        if (std::strtod(buf, nullptr) == x[i]) {
          r = buf;
          break;
        }
      }
    }
    if (std::isfinite(x[i]) && r.find_first_of(".e") == std::string::npos) r += ".0";
    out += r;
  }
  return out + "]";
}

inline Vec take(const Vec& x, const Idx& idx) {
  Vec out(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) out[i] = x[idx[i]];
  return out;
}

inline void take(const Vec& x, const Idx& idx, Vec& out) {  // the same into out (no allocation)
  out.resize(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) out[i] = x[idx[i]];
}

// state.py: a 3×3 skew matrix [r]× and geometry.py::point_transform B = [I  −[r]×]
inline Eigen::Matrix3d skew(const Vec3& r) {
  Eigen::Matrix3d S;
  S << 0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0;
  return S;
}

inline Eigen::Matrix<double, 3, 6> point_transform(const Vec3& r) {
  Eigen::Matrix<double, 3, 6> B;
  B.leftCols<3>().setIdentity();
  B.rightCols<3>() = -skew(r);
  return B;
}

// linalg.py::inverse_small (cofactors for m ≤ 3); returns false when A2 is exactly singular
inline bool inverse_small(const Mat& A2, Mat& inv) {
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
inline double sigma_max(const Mat& A) {
  if (A.rows() == 1) return std::sqrt(A.row(0).dot(A.row(0)));
  if (A.rows() == 2) {
    const Mat G = A * A.transpose();
    const double half = 0.5 * (G(0, 0) - G(1, 1));
    return std::sqrt(0.5 * (G(0, 0) + G(1, 1)) + std::sqrt(half * half + G(0, 1) * G(0, 1)));
  }
  return Eigen::JacobiSVD<Mat>(A).singularValues()[0];
}

inline double sigma_min_square(const Mat& A2) {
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

inline double condition(const Mat& A, const Mat& A2) {
  const double smin = sigma_min_square(A2);
  if (!(smin > 0.0)) return Inf;
  return sigma_max(A) / smin;
}

// plant.py::_solve_spd: S⁻¹ r for a small SPD S (a division, Cramer's rule, Cholesky)
inline Vec solve_spd(const Mat& S, const Vec& r) {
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

// The small products of the hot path without Eigen's run-time dispatch, bit for bit what
// Eigen 3.4 computes for them (held by the agreement tests and by the compiled runs' logs):
// * gemv: `out.noalias() = A * x` (``add``: `+=`), Eigen's column-major GEMV kernel
//   (products/GeneralMatrixVector.h): c_i = Σ_j A_ij x_j accumulated from 0 in the order of j,
//   then out_i = c_i·1 + out_i (evalTo zeroes out first); a 1-row A (Eigen takes its inner
//   product) or ≥ 128 columns (Eigen blocks them) are left to Eigen;
// * row_times: `out.noalias() = G * P` for a 1-row G (the lazy coefficient-based product,
//   one coefficient at a time: (G0 P0j + G1 P1j) + …, in order).
inline void gemv(const Mat& A, const Vec& x, Vec& out, bool add) {
  const Eigen::Index rows = A.rows(), cols = A.cols();
  if (rows == 1 || cols >= 128) {
    if (add)
      out.noalias() += A * x;
    else
      out.noalias() = A * x;
    return;
  }
  if (!add) out.setZero(rows);
  const double* a = A.data();
  for (Eigen::Index i = 0; i < rows; ++i) {
    double c = 0.0;
    for (Eigen::Index j = 0; j < cols; ++j) c = a[i + j * rows] * x[j] + c;
    out[i] = c * 1.0 + out[i];
  }
}

template <typename P>
inline void row_times(const Mat& G, const Eigen::MatrixBase<P>& Pm, Mat& out) {
  const Eigen::Index k = G.cols(), cols = Pm.cols();
  out.resize(1, cols);
  for (Eigen::Index j = 0; j < cols; ++j) {
    double sum = G(0, 0) * Pm(0, j);
    for (Eigen::Index i = 1; i < k; ++i) sum = sum + G(0, i) * Pm(i, j);
    out(0, j) = sum;
  }
}

inline double norm(const Vec& phi) {  // psi.py::_norm
  if (phi.size() == 1) return std::abs(phi[0]);
  double s = 0.0;
  for (Eigen::Index i = 0; i < phi.size(); ++i) s += phi[i] * phi[i];
  return std::sqrt(s);
}

// projection.py::Projection.__call__, kind "pomet_praly" (11), with bounds M² and
// 1/(ε² + 2εM) given (θ̂'s projection; the integral's anti-windup Proj_η: M = L, ε = L/10)
inline void pomet_praly(const Vec& theta, const Vec& rho, const Vec& M2, const Vec& inv_den, Vec& out) {
  out = rho;
  for (int i = 0; i < theta.size(); ++i) {
    const double th = theta[i];
    const double sq = th * th;
    if (sq <= M2[i]) continue;
    const double ell = (sq - M2[i]) * inv_den[i];
    if (ell > 0.0 && th * rho[i] > 0.0) out[i] = (1.0 - ell) * rho[i];
  }
}

inline Vec pomet_praly(const Vec& theta, const Vec& rho, const Vec& M2, const Vec& inv_den) {
  Vec out;
  pomet_praly(theta, rho, M2, inv_den, out);
  return out;
}


}  // namespace hfcore
