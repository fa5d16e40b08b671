// Signals (signal.hpp): the terms' sums, the piecewise terms' evaluation.
#include "signal.hpp"

#include "numeric.hpp"

namespace hfcore {

void Signal::value(double t, Vec& x, Vec& dx, Vec& ddx) const {
  // Sinusoid.__call__ (one sine, one cosine), Constant (c, 0, 0), Sum (a + b, term by term);
  // the piecewise terms (polynomials, splines, cubic pieces) first as vectors into their
  // scratch buffers, then element by element, the terms in order (the same sums), without a
  // temporary
  if (terms.empty()) {
    x.setZero(size);
    dx.setZero(size);
    ddx.setZero(size);
    return;
  }
  x.resize(size);  // every entry is set by the first term
  dx.resize(size);
  ddx.resize(size);
  if (piece_x.size() != terms.size()) {
    piece_x.resize(terms.size()), piece_dx.resize(terms.size()), piece_ddx.resize(terms.size());
  }
  for (std::size_t j = 0; j < terms.size(); ++j) {
    if (terms[j].kind == Term::BASIC) continue;
    piece_x[j].resize(size), piece_dx[j].resize(size), piece_ddx[j].resize(size);
    terms[j].pieces(t, piece_x[j], piece_dx[j], piece_ddx[j]);
  }
  for (int i = 0; i < size; ++i) {
    bool first = true;
    for (std::size_t j = 0; j < terms.size(); ++j) {
      const Term& term = terms[j];
      double a, b, c;
      if (term.kind != Term::BASIC) {
        a = piece_x[j][i], b = piece_dx[j][i], c = piece_ddx[j][i];
      } else if (term.sinusoid) {
        const double angle = term.omega[i] * t + term.phase[i];
        const double s = std::sin(angle);
        const double aw = term.amplitude[i] * term.omega[i];
        a = term.offset[i] + term.amplitude[i] * s;
        b = aw * std::cos(angle);
        c = -(aw * term.omega[i]) * s;
      } else {
        a = term.offset[i];
        b = 0.0;
        c = 0.0;
      }
      if (first) {
        x[i] = a, dx[i] = b, ddx[i] = c;
        first = false;
      } else {
        x[i] += a, dx[i] += b, ddx[i] += c;
      }
    }
  }
}

namespace {

// Polynomial._eval: np.polynomial.polynomial.polyval (Horner from the highest power,
// c₀ = c[−1] + t·0, then c₀ = c[−i] + c₀ t); zeros for no coefficients
void polyval(const Mat& c, double t, Vec& out) {
  const Eigen::Index k = c.rows();
  if (k == 0) {
    out.setZero();
    return;
  }
  out = c.row(k - 1).transpose();
  for (Eigen::Index j = 0; j < out.size(); ++j) out[j] = out[j] + t * 0.0;
  for (Eigen::Index i = k - 2; i >= 0; --i)
    for (Eigen::Index j = 0; j < out.size(); ++j) out[j] = c(i, j) + out[j] * t;
}

// scipy/interpolate/_ppoly.pyx::evaluate_poly1 (the power sum Σ c[K−1−k] s^(k−ν) k!/(k−ν)!,
// term by term from the constant) at s = t − x_i of the interval find_interval_ascending
// picks (x_i ≤ t < x_{i+1}, the last interval closed, extrapolating outside)
void ppoly(const std::vector<Mat>& c, const std::vector<double>& x, double t, int dx, Vec& out) {
  const Eigen::Index size = c.front().cols();
  out.resize(size);
  if (std::isnan(t)) {
    out.setConstant(NaN);
    return;
  }
  const long last = long(x.size()) - 2;
  long i = long(std::upper_bound(x.begin(), x.end(), t) - x.begin()) - 1;
  i = std::min(std::max(i, 0L), last);
  const Mat& ci = c[i];
  const double s = t - x[i];
  const int order = int(ci.rows());
  for (Eigen::Index j = 0; j < size; ++j) {
    double res = 0.0, z = 1.0;
    for (int kp = 0; kp < order; ++kp) {
      double prefactor = 1.0;
      if (dx > 0) {
        if (kp < dx) continue;
        for (int k = kp; k > kp - dx; --k) prefactor *= k;
      }
      res = res + ci(order - kp - 1, j) * z * prefactor;
      if (kp < order - 1 && kp >= dx) z *= s;
    }
    out[j] = res;
  }
}

}  // namespace

void Signal::Term::pieces(double t, Vec& x, Vec& dx, Vec& ddx) const {
  if (kind == POLYNOMIAL) {  // Polynomial.value, .first, .second (polyval of c, c', c'')
    polyval(coefficients[0], t, x);
    polyval(coefficients[1], t, dx);
    polyval(coefficients[2], t, ddx);
    return;
  }
  if (kind == SPLINE) {  // Spline.value, .first, .second: CubicSpline(t, ν)
    ppoly(coefficients, breaks, t, 0, x);
    ppoly(coefficients, breaks, t, 1, dx);
    ppoly(coefficients, breaks, t, 2, ddx);
    return;
  }
  // CUBIC: reference/task_space.py::TaskSpaceTrajectory._segment and __call__ (Horner)
  if (!(start <= t && t <= end))
    throw CoreError("TrajectoryError", subject + " was built for t in [" + fmt("%g", start) +
                                           ", " + fmt("%g", end) + "] s, asked at t = " +
                                           fmt("%g", t));
  const long n_pieces = long(coefficients.size());
  long i = long(std::upper_bound(breaks.begin(), breaks.end(), t) - breaks.begin()) - 1;
  i = std::min(std::max(i, 0L), n_pieces - 1);
  const Mat& c = coefficients[i];
  const double h = t - breaks[i];
  const Eigen::Index size = c.cols();
  x.resize(size), dx.resize(size), ddx.resize(size);
  for (Eigen::Index j = 0; j < size; ++j) {
    const double c0 = c(0, j), c1 = c(1, j), c2 = c(2, j), c3 = c(3, j);
    x[j] = ((c0 * h + c1) * h + c2) * h + c3;
    dx[j] = (3.0 * c0 * h + 2.0 * c1) * h + c2;
    ddx[j] = 6.0 * c0 * h + 2.0 * c1;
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

}  // namespace hfcore
