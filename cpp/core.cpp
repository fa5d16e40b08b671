// The kernels of holoforce's compiled core (see core.hpp). Each function names the Python
// function it mirrors; the arithmetic follows the Python expressions term by term so that the
// two paths agree to round-off (tests/test_core_kernels.py, tests/test_core_runs.py).
#include "kinematics.hpp"
#include "kind_expression.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

// pinocchio/algorithm/regressor.hpp, declared only: its inline definition does not compile when
// instantiated here (Pinocchio 4.1, the universal joint); libpinocchio_default exports the
// explicit instantiation for VectorXd arguments, which this declaration links to.
namespace pinocchio {
template<typename Scalar, int Options, template<typename, int> class JointCollectionTpl,
         typename ConfigVectorType, typename TangentVectorType1, typename TangentVectorType2>
typename DataTpl<Scalar, Options, JointCollectionTpl>::MatrixXs& computeJointTorqueRegressor(
    const ModelTpl<Scalar, Options, JointCollectionTpl>& model,
    DataTpl<Scalar, Options, JointCollectionTpl>& data,
    const Eigen::MatrixBase<ConfigVectorType>& q, const Eigen::MatrixBase<TangentVectorType1>& v,
    const Eigen::MatrixBase<TangentVectorType2>& a);
}  // namespace pinocchio

namespace hfcore {

namespace {

constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;
//: plant.py::_ONE_STEP
constexpr double ONE_STEP = 1e-10;

bool finite(const Vec& x) {  // closed_loop._finite
  return x.allFinite();
}

double max_abs(const Vec& x) {  // closed_loop._max_abs / plant._max_abs (NaN if an entry is NaN)
  double out = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double a = std::abs(x[i]);
    if (std::isnan(a)) return NaN;
    out = std::max(out, a);
  }
  return out;
}

double sign(double x) { return double(x > 0.0) - double(x < 0.0); }  // np.sign, sign(0) = 0

double coulomb_column(double dq, double band) {
  // parameters.py::coulomb_columns / coulomb_column: sign(q̇) for ε = 0, sat(q̇/ε) =
  // clip(q̇/ε, −1, 1) for ε > 0 (a division and a clip: the same bits as NumPy's)
  if (!(band > 0.0)) return sign(dq);
  const double x = dq / band;
  return x < -1.0 ? -1.0 : x > 1.0 ? 1.0 : x;
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string rounded(const Vec& q, int digits) {  // np.round(q, digits).tolist()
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

std::string py_list(const Vec3& x) {  // np.ndarray.tolist() printed by Python: repr per entry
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

Vec take(const Vec& x, const Idx& idx) {
  Vec out(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) out[i] = x[idx[i]];
  return out;
}

void take(const Vec& x, const Idx& idx, Vec& out) {  // the same into out (no allocation)
  out.resize(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) out[i] = x[idx[i]];
}

// state.py: a 3×3 skew matrix [r]× and geometry.py::point_transform B = [I  −[r]×]
Eigen::Matrix3d skew(const Vec3& r) {
  Eigen::Matrix3d S;
  S << 0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0;
  return S;
}

Eigen::Matrix<double, 3, 6> point_transform(const Vec3& r) {
  Eigen::Matrix<double, 3, 6> B;
  B.leftCols<3>().setIdentity();
  B.rightCols<3>() = -skew(r);
  return B;
}

// linalg.py::inverse_small (cofactors for m ≤ 3); returns false when A2 is exactly singular
bool inverse_small(const Mat& A2, Mat& inv) {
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
double sigma_max(const Mat& A) {
  if (A.rows() == 1) return std::sqrt(A.row(0).dot(A.row(0)));
  if (A.rows() == 2) {
    const Mat G = A * A.transpose();
    const double half = 0.5 * (G(0, 0) - G(1, 1));
    return std::sqrt(0.5 * (G(0, 0) + G(1, 1)) + std::sqrt(half * half + G(0, 1) * G(0, 1)));
  }
  return Eigen::JacobiSVD<Mat>(A).singularValues()[0];
}

double sigma_min_square(const Mat& A2) {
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

double condition(const Mat& A, const Mat& A2) {
  const double smin = sigma_min_square(A2);
  if (!(smin > 0.0)) return Inf;
  return sigma_max(A) / smin;
}

// plant.py::_solve_spd: S⁻¹ r for a small SPD S (a division, Cramer's rule, Cholesky)
Vec solve_spd(const Mat& S, const Vec& r) {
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
void gemv(const Mat& A, const Vec& x, Vec& out, bool add) {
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
void row_times(const Mat& G, const Eigen::MatrixBase<P>& Pm, Mat& out) {
  const Eigen::Index k = G.cols(), cols = Pm.cols();
  out.resize(1, cols);
  for (Eigen::Index j = 0; j < cols; ++j) {
    double sum = G(0, 0) * Pm(0, j);
    for (Eigen::Index i = 1; i < k; ++i) sum = sum + G(0, i) * Pm(i, j);
    out(0, j) = sum;
  }
}

double norm(const Vec& phi) {  // psi.py::_norm
  if (phi.size() == 1) return std::abs(phi[0]);
  double s = 0.0;
  for (Eigen::Index i = 0; i < phi.size(); ++i) s += phi[i] * phi[i];
  return std::sqrt(s);
}

}  // namespace

// --- signals ---------------------------------------------------------------------------------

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

// --- kinematics ------------------------------------------------------------------------------

Constraint::Constraint() = default;
Constraint::~Constraint() = default;
Law::Law() = default;
Law::~Law() = default;
Plant::Plant() = default;
Plant::~Plant() = default;

std::shared_ptr<Kinematics> copy_kinematics(const Kinematics& kin) {
  return std::make_shared<Kinematics>(kin.model);
}

int kinematics_nv(const Kinematics& kin) { return kin.model.nv; }

void Kinematics::configure(const Vec& q, const Vec* dq, bool frames) {
  // Configuration._compute
  jacobian_fid = -1;
  if (dq == nullptr)
    pinocchio::computeJointJacobians(model, data, q);
  else
    pinocchio::computeJointJacobiansTimeVariation(model, data, q, *dq);
  if (frames) pinocchio::updateFramePlacements(model, data);
}

Eigen::Matrix<double, 6, Eigen::Dynamic> Kinematics::frame_jacobian(int fid) {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, model.nv);
  pinocchio::getFrameJacobian(model, data, fid, LWA, J);
  return J;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> Kinematics::frame_jacobian_dot(int fid) {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, model.nv);
  pinocchio::getFrameJacobianTimeVariation(model, data, fid, LWA, J);
  return J;
}

const Mat6x& Kinematics::frame_jacobian_ref(int fid) {
  if (fid != jacobian_fid) {  // else the same frame at the same configuration: the same J
    jacobian.setZero(6, model.nv);
    pinocchio::getFrameJacobian(model, data, fid, LWA, jacobian);
    jacobian_fid = fid;
  }
  return jacobian;
}

void Kinematics::frame_jacobian(int fid, Mat6x& J) { J = frame_jacobian_ref(fid); }

void Kinematics::frame_jacobian_dot(int fid, Mat6x& J) {
  J.setZero(6, model.nv);
  pinocchio::getFrameJacobianTimeVariation(model, data, fid, LWA, J);
}

// --- the constraint ----------------------------------------------------------------------------

void Constraint::motion_at(double t) const {
  // constraints/motion.py: the motion's (d, ḋ, d̈) memoised per instant
  if (t == motion_t) return;
  motion.value(t, motion_d, motion_dd, motion_ddd);
  motion_t = t;
}

void Constraint::surface(const Vec3& p, double t, Vec& h, Mat& G, Vec& h_t) const {
  if (kind == SurfaceKind::line) {
    // LineConstraint._residual: h = Nᵀ p − Nᵀ c (at rest), Nᵀ (p − c_m) − Nᵀ c, ∂h/∂t = −Nᵀ ċ_m
    G = normals_t;
    if (!moving) {
      h = normals_t * p - line_offsets;
      h_t = Vec::Zero(2);
      return;
    }
    motion_at(t);
    const Vec &c = motion_d, &dc = motion_dd;
    h = normals_t * Vec3(p - c) - line_offsets;
    h_t = -(normals_t * dc);
    return;
  }
  if (kind == SurfaceKind::point) {
    // PointConstraint._residual: h = p − c (− c_m(t)), G = I, ∂h/∂t = −ċ_m
    G = Mat::Identity(3, 3);
    if (!moving) {
      h = p - point;
      h_t = Vec::Zero(3);
      return;
    }
    motion_at(t);
    const Vec &c = motion_d, &dc = motion_dd;
    h = Vec3(p - point) - c;
    h_t = -dc;
    return;
  }
  if (kind == SurfaceKind::sphere) {
    // SphereConstraint._residual (and _centre): e = p − c(t), h = ‖e‖ − r, G = n̂ᵀ = eᵀ/‖e‖,
    // ∂h/∂t = −n̂ᵀ ċ
    Vec3 c = center;
    if (moving) {
      motion_at(t);
      c = center + motion_d;
    }
    const Vec& dc = motion_dd;
    const Vec3 e = p - c;
    const double dist = std::sqrt(e.dot(e));
    if (dist < 1e-9)  // sphere.py::MIN_DISTANCE
      throw CoreError("ConstraintError", name + ": the contact point is at the sphere's centre " +
                                             py_list(c) + ", where its normal is undefined");
    const Vec3 n = e / dist;
    G = n.transpose();
    h = Vec::Constant(1, dist - radius);
    h_t = moving ? Vec::Constant(1, -(n.dot(dc))) : Vec::Zero(1);
    return;
  }
  // PlaneConstraint._residual / _at: h = G p − (c + d(t)), G = nᵀ, ∂h/∂t = −ḋ
  G = normal.transpose();
  h.resize(1);
  h_t.setZero(1);
  if (!moving) {
    h[0] = normal.dot(p) - offset;
    return;
  }
  motion_at(t);
  h[0] = normal.dot(p) - (offset + motion_d[0]);
  h_t[0] = -motion_dd[0];
}

bool Constraint::h_tt(double t, Vec& out) const {  // PlaneConstraint._h_tt: −d̈ (None at rest)
  if (!moving) return false;
  motion_at(t);
  if (kind == SurfaceKind::line) {  // LineConstraint._h_tt: −Nᵀ c̈_m
    out = -(normals_t * motion_ddd);
    return true;
  }
  if (kind == SurfaceKind::point) {  // PointConstraint._h_tt: −c̈_m
    out = -motion_ddd;
    return true;
  }
  out.resize(1);
  out[0] = -motion_ddd[0];
  return true;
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
  const Vec3 pf = kin.data.oMf[frame_id].translation();
  Vec3 p;
  Mat& Jp = w.Jp;
  Mat& Jdp = w.Jdp;
  const bool direct = !has_offset;  // J_p, J̇_p are the top rows of J_f, J̇_f
  if (!has_offset) {
    p = pf;
    if (rates) kin.frame_jacobian_dot(frame_id, w.Jfd);
  } else {
    const Vec3 r = kin.data.oMf[frame_id].rotation() * local_point;
    const auto B = point_transform(r);
    w.P3.noalias() = B * Jf;
    Jp = w.P3;
    p = pf + r;
    if (rates) {
      const Vec3 rdot = B.rightCols<3>() * (Jf.bottomRows<3>() * (*dq));
      kin.frame_jacobian_dot(frame_id, w.Jfd);
      w.P3d.noalias() = B * w.Jfd - skew(rdot) * Jf.bottomRows<3>();
      Jdp = w.P3d;
    }
  }
  if (kind == SurfaceKind::expression) {  // φ = f(p, ..., q, t): kind_expression.cpp
    if (direct) {
      Jp = Jf.topRows<3>();
      if (rates) Jdp = w.Jfd.topRows<3>();
    }
    expression->evaluate(kin, p, Jp, rates ? &Jdp : nullptr, q, dq, t, v);
    return;
  }
  Mat& G = w.G;
  surface(p, t, v.phi, G, v.phi_t);
  if (direct && (G.rows() != 1 || kind == SurfaceKind::sphere)) {  // the copies the kinds read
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
  if (kind == SurfaceKind::sphere) {  // a G that varies with p: the kind's _rates
    sphere_rates(p, Jp, Jdp, *dq, G, t, v);
    return;
  }
  if (G.rows() == 1 && direct)
    row_times(G, w.Jfd.topRows<3>(), v.A_dot);
  else if (G.rows() == 1)
    row_times(G, Jdp, v.A_dot);
  else
    v.A_dot.noalias() = G * Jdp;
  v.drift.noalias() = v.A_dot * (*dq);
  if (h_tt(t, w.htt)) v.drift += w.htt;
}

void Constraint::sphere_rates(const Vec3& p, const Mat& Jp, const Mat& Jdp, const Vec& dq,
                              const Mat& G, double t, Values& v) const {
  // SphereConstraint._rates: ė = J_p q̇ − ċ, ṅ = (ė − (n̂ᵀė) n̂)/‖e‖, a₀ = J̇_p q̇ − c̈,
  // Ȧ = n̂ᵀ J̇_p + ṅᵀ J_p, drift = n̂ᵀ a₀ + ṅᵀ ė
  Vec3 c = center;
  if (moving) {
    motion_at(t);
    c = center + motion_d;
  }
  const Vec &dc = motion_dd, &ddc = motion_ddd;
  const Vec3 e = p - c;
  const double dist = std::sqrt(e.dot(e));
  const Vec3 n = G.row(0).transpose();
  Vec3 edot = Jp * dq;
  if (moving) edot = edot - dc;
  const Vec3 ndot = (edot - n.dot(edot) * n) / dist;
  Vec3 a0 = Jdp * dq;
  if (moving) a0 = a0 - ddc;
  v.A_dot = (n.transpose() * Jdp + ndot.transpose() * Jp);
  v.drift = Vec::Constant(1, n.dot(a0) + ndot.dot(edot));
}

void Constraint::residual(const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const {
  // FrameConstraint.residual: one computeFrameJacobian, then (G B) J_f for an offset point
  Kinematics& kin = *residual_kin;
  if (kind == SurfaceKind::expression) {  // kind_expression.cpp
    expression->residual(kin, frame_id, has_offset, local_point, q, t, phi, A, phi_t);
    return;
  }
  Mat6x& Jf = w.Jfd;  // (evaluate's J̇_f buffer: residual and evaluate never overlap)
  Jf.setZero(6, n);
  pinocchio::computeFrameJacobian(kin.model, kin.data, q, frame_id, LWA, Jf);
  const auto& oMf = kin.data.oMf[frame_id];
  Mat& G = w.Gr;
  if (has_offset) {
    const Vec3 r = oMf.rotation() * local_point;
    surface(oMf.translation() + r, t, phi, G, phi_t);
    A.noalias() = (G * point_transform(r)) * Jf;
    return;
  }
  surface(oMf.translation(), t, phi, G, phi_t);
  if (G.rows() == 1)
    row_times(G, Jf.topRows<3>(), A);
  else
    A.noalias() = G * Jf.topRows<3>();
}

double Constraint::certified_step_squared(bool square) const {
  // ManifoldSolver._certified_step_squared
  const double L = curvature_bound;
  if (std::isnan(L) || !square) return -1.0;
  return L > 0 ? 0.2 * newton_tol / (std::sqrt(double(m)) * L) : Inf;
}

void Constraint::newton(const Vec& q0, double t, const Idx& idx, const char* what,
                        const Vec& where, Values* first, Root& root) const {
  // ManifoldSolver._newton: Newton / Gauss–Newton on φ(q, t) = 0 in q[idx], backtracking
  // (into root; the iterates are the scratch buffers w)
  Vec& q = w.q;
  q = q0;
  Vec &phi = w.phi, &phi_t = w.phi_t;
  Mat& A = w.A;
  root.phi_valid = true;
  residual(q, t, phi, A, phi_t);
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
  for (int it = 0; it < newton_max_iter; ++it) {
    if (err <= newton_tol) break;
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
                      name + ": A2 = ∂φ/∂q2 is singular during " + what + " at q = " +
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
      ++evaluations;
      err_trial = norm(phi_trial);
      if (err_trial < err || err_trial <= newton_tol) break;
      alpha *= 0.5;
      if (alpha < 1e-4) break;
    }
    if (!(err_trial < err) && !(err_trial <= newton_tol)) break;
    q.swap(trial), phi.swap(phi_trial), A.swap(A_trial), phi_t.swap(phi_t_trial);
    err = err_trial;
  }
  if (err <= std::max(newton_tol, 1e-10) && std::isfinite(err)) {
    root.q = q, root.phi = phi, root.A = A, root.phi_t = phi_t;
    return;
  }
  throw CoreError("ProjectionError",
                  name + ": no solution for " + what + " at " + rounded(where, 6) + ", t = " +
                      fmt("%g", t) + ": ‖φ‖ = " + fmt("%.3g", err) + " after " +
                      std::to_string(evaluations) +
                      " evaluations (is the surface within reach from there?)");
}

void Constraint::psi_from_state(const Vec& q, double t, Vec& q_m, Values& at_q,
                                Values& at_q_m) const {
  // ManifoldSolver.psi_from_state (its warm-start memory is not used by the closed loop)
  Root& root = w.root;
  newton(q, t, q2, "psi", q, &at_q, root);
  q_m = root.q;
  if (root.phi_valid) {
    at_q_m.phi = root.phi, at_q_m.A = root.A, at_q_m.phi_t = root.phi_t;
  } else {
    residual(q_m, t, at_q_m.phi, at_q_m.A, at_q_m.phi_t);
  }
}

Values Constraint::evaluate_at(const Vec& q, const Vec* dq, double t) const {
  Kinematics kin(residual_kin->model);
  kin.configure(q, dq);
  return evaluate(kin, q, dq, t, true);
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
  for (int i = 0; i < n1; ++i) vm.J(q1[i], i) = 1.0;
  vm.v.setZero(n);
  const int k = single_q2();
  if (k >= 0) {
    const double a2 = A(0, k);
    const double cond = a2 != 0.0 ? std::sqrt(A.row(0).dot(A.row(0))) / std::abs(a2) : Inf;
    if (!(cond < max_condition))
      throw CoreError("SingularPartitionError",
                      name + ": A2 = ∂φ/∂q2 is ill-conditioned (condition number " +
                          fmt("%.3g", cond) + " ≥ " + fmt("%.3g", max_condition) + ") at q = " +
                          rounded(q, 4));
    const double inv = 1.0 / a2;
    for (int i = 0; i < n1; ++i) vm.J(k, i) = A(0, q1[i]) * -inv;
    vm.v[k] = -(inv * phi_t[0]);
    vm.inv.resize(1, 1);
    vm.inv(0, 0) = inv;
    vm.cond = cond;
    return;
  }
  Mat A2(m, m), A1(m, n1);
  for (int j = 0; j < m; ++j) A2.col(j) = A.col(q2[j]);
  for (int j = 0; j < n1; ++j) A1.col(j) = A.col(q1[j]);
  Mat inv;
  const bool ok = inverse_small(A2, inv);
  const double cond = ok ? condition(A, A2) : Inf;
  if (!(cond < max_condition))
    throw CoreError("SingularPartitionError",
                    name + ": A2 = ∂φ/∂q2 is ill-conditioned (condition number " +
                        fmt("%.3g", cond) + " ≥ " + fmt("%.3g", max_condition) + ") at q = " +
                        rounded(q, 4));
  const Mat JA = -(inv * A1);
  const Vec vv = -(inv * phi_t);
  for (int j = 0; j < m; ++j) {
    vm.J.row(q2[j]) = JA.row(j);
    vm.v[q2[j]] = vv[j];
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
  for (int j = 0; j < m; ++j) Jd.row(q2[j]) = rows.row(j);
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
  for (int j = 0; j < m; ++j) vd[q2[j]] = rows[j];
  return vd;
}

// --- the law -----------------------------------------------------------------------------------

void Gain::set(const Mat& G) {  // GainOperator.__init__
  matrix = G;
  diagonal = G.diagonal();
  is_diagonal = (G - Mat(diagonal.asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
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

namespace {

// MotionForceController.nominal_terms: ψ*'s Newton solve from the measured q, its failure a
// ControlError naming the measured q1
void psi_for_law(const Constraint& c, const Vec& q, double t, Vec& q_m, Values& at_q,
                 Values& at_q_m) {
  try {
    c.psi_from_state(q, t, q_m, at_q, at_q_m);
  } catch (const CoreError& exc) {
    if (exc.kind != "ProjectionError" && exc.kind != "SingularPartitionError") throw;
    throw CoreError("ControlError",
                    "no q2 = ψ*(q1, t) on the nominal constraint '" + c.name +
                        "' for the measured q1 = " + rounded(take(q, c.q1), 6) + " at t = " +
                        fmt("%g", t) + " (needed for J*(q1)): " + exc.what());
  }
}

}  // namespace

void Law::nominal_terms(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A) const {
  // MotionForceController.nominal_terms, for evaluate_at = "measured" (the q, q̇ of Y are
  // the measured ones; evaluate_at = "nominal_manifold" is not compiled)
  const Constraint& c = *constraint;
  if (jacobian_at_measured) {
    terms_at(q, dq, t, nullptr, J, Jd, A);
    return;
  }
  Vec& q_m = w.q_m;
  Values &at_q = w.at_q, &at_q_m = w.at_q_m;
  psi_for_law(c, q, t, q_m, at_q, at_q_m);
  VelocityMap& known = w.known;
  c.velocity_map(at_q_m.A, at_q_m.phi_t, q_m, known);
  take(dq, c.q1, w.dq1_m);
  gemv(known.J, w.dq1_m, w.Jdq1, false);  // J* q̇1
  w.dq_m = w.Jdq1 + known.v;
  terms_at(q_m, w.dq_m, t, &known, J, Jd, A);
  A = at_q.A;  // A* at the measured q
}

void Law::set_standard(const std::string& model_text, const std::string& fr, bool arm,
                       const Idx& cols) {
  regressor_kind = RegressorKind::standard;
  reg = make_kinematics(model_text);
  reg_2g = make_kinematics(model_text);
  reg_2g->model.gravity.linear(2.0 * reg->model.gravity.linear());
  reg_2g->model.gravity.angular(2.0 * reg->model.gravity.angular());
  friction = fr, armature = arm, columns = cols;
  const int nv = reg->model.nv;
  n_inertial = 10 * (reg->model.njoints - 1);
  const int n_fric = fr == "joint" ? nv : fr == "shared" ? 1 : 0;
  n_standard = n_inertial + 2 * n_fric + (arm ? nv : 0);
}

Mat Law::standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const {
  Mat Y;
  standard_regressor(q, dq, u, du, Y);
  return Y;
}

void Law::standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                             Mat& Y_out) const {
  // parameters.py::StandardParameterization.regressor_unchecked: two RNEA regressors,
  // R_2g(q, (q̇+u)/2, u̇) − R_g(q, (q̇−u)/2, 0), then the friction and armature columns
  const int nv = reg->model.nv;
  Vec& w1 = w.w1;
  w1 = dq + u;
  w1 *= 0.5;
  Mat& Y = columns.empty() ? Y_out : w.Ystd;
  Y.resize(nv, n_standard);  // the inertial columns are assigned next: zero the others only
  Y.rightCols(n_standard - n_inertial).setZero();
  Y.leftCols(n_inertial) =
      pinocchio::computeJointTorqueRegressor(reg_2g->model, reg_2g->data, q, w1, du);
  Vec &w2 = w.w2, &zero = w.zero;  // VectorXd: the exported instantiation
  w2 = dq - w1;
  zero.setZero(nv);
  Y.leftCols(n_inertial) -=
      pinocchio::computeJointTorqueRegressor(reg->model, reg->data, q, w2, zero);
  int col = n_inertial;
  if (friction == "joint") {
    for (int i = 0; i < nv; ++i)
      Y(i, col + i) = dq[i], Y(i, col + nv + i) = coulomb_column(dq[i], coulomb_band);
    col += 2 * nv;
  } else if (friction == "shared") {
    for (int i = 0; i < nv; ++i)
      Y(i, col) = dq[i], Y(i, col + 1) = coulomb_column(dq[i], coulomb_band);
    col += 2;
  }
  if (armature)
    for (int i = 0; i < nv; ++i) Y(i, col + i) = du[i];
  if (columns.empty()) return;
  Mat& base = Y_out;  // BaseParameterization.regressor_unchecked: Y[:, idx_1]
  base.resize(nv, columns.size());
  for (size_t j = 0; j < columns.size(); ++j) base.col(j) = Y.col(columns[j]);
}

Mat Law::regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const {
  Mat Y;
  regressor(q, dq, u, du, Y);
  return Y;
}

void Law::regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du, Mat& Y) const {
  if (regressor_kind == RegressorKind::standard) return standard_regressor(q, dq, u, du, Y);
  // models/paper_two_link.py::PaperTwoLinkParameterization.regressor_unchecked
  const double q1 = q[0], q2 = q[1], dq1 = dq[0], dq2 = dq[1], u1 = u[0], u2 = u[1],
               du1 = du[0], du2 = du[1];
  const double k = kappa;
  const double c2 = std::cos(q2), s2 = std::sin(q2);
  const double gc1 = g * std::cos(q1), gc12 = g * std::cos(q1 + q2);
  Y.resize(2, 6);
  Y << k * du1, k * (2.0 * c2 * du1 + c2 * du2 - s2 * dq2 * u1 - s2 * (dq1 + dq2) * u2),
      k * (du2 + gc12), k * gc1, dq1, coulomb_column(dq1, coulomb_band),  //
      0.0, k * (c2 * du1 + s2 * dq1 * u1), k * (du1 + du2 + gc12), 0.0, dq2,
      coulomb_column(dq2, coulomb_band);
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
  if (evaluate_at_measured)
    nominal_terms(q, dq, t, J, Jd, A);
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
  take(q_e, c.q1, q1);  // the measured q1 in both modes
  take(dq_e, c.q1, dq1);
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
  gemv(J, q_a, u, false);  // u = J q_a
  gemv(Jd, q_a, du, false);  // u̇ = J̇ q_a + J q̇_a
  gemv(J, dq_a, du, true);
  Mat& Y = w.Y;
  regressor(q_e, dq_e, u, du, Y);
  Vec& force = w.force;
  force = out.lam_d + kf * out.e_f;
  if (force_extension != ForceExtension::none) extension_force(out, x, Y, A, force);  // + η
  if (m == 1) {
    gemv(Y, out.theta_hat, w.y_theta, false);  // Y θ̂
    out.tau = w.y_theta - A.row(0).transpose() * force[0];
  } else {
    out.tau.noalias() = Y * out.theta_hat - A.transpose() * force;
  }
  Vec& motion = w.motion;
  K.apply(out.s, motion);
  if (use_robust) {
    double y2_sq = y2_fixed;
    if (std::isnan(y2_sq)) {  // robust.py::y2_norm_squared
      if (m == 1) {
        y2_sq = Y.row(c.q2[0]).dot(Y.row(c.q2[0]));
      } else {
        Mat& rows = w.rows;
        rows.resize(m, r);
        for (int j = 0; j < m; ++j) rows.row(j) = Y.row(c.q2[j]);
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
    const double gain = coefficient * y2_sq + km * out.e_m.dot(out.e_m);
    two_Pm.apply(out.e_m, out.v_a);  // v_a = 2 Pm e_m + gain s
    out.v_a += gain * out.s;
    motion = motion + out.v_a;
  } else {
    out.v_a.setZero(n1);
  }
  for (int i = 0; i < n1; ++i) out.tau[c.q1[i]] += motion[i];  // + E1 (K s + v_a)
  out.has_rho = adapt;
  if (adapt) {  // ρ = Γ Yᵀ J* s (10)
    gemv(J, out.s, w.Js, false);
    w.YtJs.noalias() = Y.transpose() * w.Js;
    Gamma.apply(w.YtJs, out.rho);
  }
  if (!out.tau.allFinite()) {  // MotionForceController._check_tau
    std::ostringstream s;
    s << "RobustAdaptiveController: the torque is not finite at t = " << fmt("%g", t);
    throw CoreError("NonFiniteError", s.str());
  }
}

namespace {

// projection.py::Projection.__call__, kind "pomet_praly" (11), with bounds M² and
// 1/(ε² + 2εM) given (θ̂'s projection; the integral's anti-windup Proj_η: M = L, ε = L/10)
void pomet_praly(const Vec& theta, const Vec& rho, const Vec& M2, const Vec& inv_den, Vec& out) {
  out = rho;
  for (int i = 0; i < theta.size(); ++i) {
    const double th = theta[i];
    const double sq = th * th;
    if (sq <= M2[i]) continue;
    const double ell = (sq - M2[i]) * inv_den[i];
    if (ell > 0.0 && th * rho[i] > 0.0) out[i] = (1.0 - ell) * rho[i];
  }
}

Vec pomet_praly(const Vec& theta, const Vec& rho, const Vec& M2, const Vec& inv_den) {
  Vec out;
  pomet_praly(theta, rho, M2, inv_den, out);
  return out;
}

}  // namespace

Vec Law::project(const Vec& theta_hat, const Vec& rho) const {
  Vec out;
  project(theta_hat, rho, out);
  return out;
}

void Law::project(const Vec& theta_hat, const Vec& rho, Vec& out) const {
  // projection.py::Projection.__call__ (11), Remark 2, none (into out)
  if (projection == ProjectionKind::pomet_praly) {
    pomet_praly(theta_hat, rho, M2, inv_den, out);
    return;
  }
  if (projection == ProjectionKind::simplified) {
    out = rho;
    for (int i = 0; i < r; ++i)
      if (!(std::abs(theta_hat[i]) <= M[i])) out[i] = 0.0;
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
    throw CoreError("NonFiniteError", "lambda for constraint '" + constraint->name +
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

// --- evaluate_at = "nominal_manifold" and the force extensions (control/force_extension.py) ----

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
  dq_m = known.J * take(dq, c.q1) + known.v;
  if (!jacobian_at_measured) {
    terms_at(q_m, dq_m, t, &known, J, Jd, A);  // A* = A*(q_m) of the same evaluation
    return;
  }
  terms_at(q, dq, t, nullptr, J, Jd, A);  // J* at the measured q
  A = at_q_m.A;                          // A* at q_m
}

Mat Law::normal_regressor(const Mat& Y, const Mat& A) const {
  // force_extension.py::normal_regressor: Y_n = A2*⁻ᵀ E2ᵀ Y (m×r), A2* = A* E2
  const Idx& q2 = constraint->q2;
  Mat A2t(m, m), rows(m, r);
  for (int j = 0; j < m; ++j) {
    rows.row(j) = Y.row(q2[j]);
    for (int i = 0; i < m; ++i) A2t(i, j) = A(j, q2[i]);
  }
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
  return Gamma(Y_n.transpose() * z) * (-kc / norm);
}

void Law::extension_force(ControlOutput& out, const Vec& x, const Mat& Y, const Mat& A,
                          Vec& force) const {
  // RobustAdaptiveController.compute, the extension's terms: λd + kf e_f + η
  if (force_extension == ForceExtension::integral) {
    out.eta = x.segment(r + m, m);
    out.eta_signal = "force_integral";
    force = force + out.eta;  // the integral's normal force
  } else if (force_extension == ForceExtension::normal_adaptive) {
    out.eta_signal = "normal_feedforward";
    out.Y_n = normal_regressor(Y, A);
    out.theta_n = x.segment(r + m, r);
    out.eta = out.Y_n * (out.theta_hat - out.theta_n);  // NormalAdaptation.force
    force = force + out.eta;                            // the normal rows get Y_n θ̂_n
  } else if (force_extension == ForceExtension::composite && adapt) {
    out.Y_n = normal_regressor(Y, A);  // for ρ_c in derivative (law.py: from cache Y, A*)
  }
}

Vec Law::extension_derivative(const ControlOutput& out, const Vec& lam_tilde,
                              const Vec& de_f) const {
  // RobustAdaptiveController.derivative with a force extension
  Vec dx(state_size());
  if (force_extension == ForceExtension::composite && out.has_rho) {
    // ρ + ρ_c, z = λ̃ + kf e_f the normal prediction error
    const Vec rho = out.rho + composite_rate(out.Y_n, lam_tilde + kf * out.e_f);
    dx.head(r) = project(out.theta_hat, rho);
  } else {
    dx.head(r) = out.has_rho ? project(out.theta_hat, out.rho) : Vec::Zero(r);
  }
  dx.segment(r, m) = de_f;
  if (force_extension == ForceExtension::integral) {  // ForceIntegral.rate: η̇ = Proj_η(η, ki_f λ̃)
    dx.tail(m) = pomet_praly(out.eta, ki_f * lam_tilde, int_M2, int_inv_den);
  } else if (force_extension == ForceExtension::normal_adaptive) {
    // NormalAdaptation.rate: θ̂̇_n = Proj(θ̂_n, ρ_c(Y_n, z_n)), z_n = λ̃ + kf e_f
    const Vec z_n = lam_tilde + kf * out.e_f;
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
  const Vec dqm = known.J * take(dq, c.q1) + known.v;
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
  const Vec q1 = take(q_e, c.q1), dq1 = take(dq_e, c.q1);
  // errors.py::motion_errors (e_m, ė_m, s)
  out.e_m = out.q1d - q1;
  const Vec de_m = out.dq1d - dq1;
  const Vec q_a = Lm(out.e_m) + out.dq1d;
  out.s = q_a - dq1;
  const Vec a1 = ddq1d + Kd(de_m) + Kp(out.e_m);
  const Vec a = J * a1 + Jd * dq1 + vd;  // desired q̈ on the constraint
  if (ct_regressor) {  // model "parameterization": M* a + h* = Y(q, q̇, q̇, a) θ̂(0)
    out.tau = regressor(q_e, dq_e, dq_e, a) * theta0;
  } else {  // Robot.mass_matrix (CRBA, the upper triangle mirrored) and Robot.bias (C q̇ + g)
    pinocchio::crba(robot->model, robot->data, q_e);
    Mat Mq = robot->data.M;
    Mq.triangularView<Eigen::StrictlyLower>() =
        Mq.transpose().triangularView<Eigen::StrictlyLower>();
    const Vec h = pinocchio::nonLinearEffects(robot->model, robot->data, q_e, dq_e);
    out.tau = Mq * a + h;
  }
  const Vec z = x.head(m);
  out.tau = out.tau - A.transpose() * (out.lam_d + ki * z);
  out.e_f = Vec::Zero(m);
  out.theta_hat = theta0;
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

// --- the plant ---------------------------------------------------------------------------------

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
  if (stick_slip)
    for (int i : sticking(dq)) stuck[i] = 1;
  for (int i = 0; i < n; ++i) {
    const double sg = stuck[i] ? 0.0 : sign(dq[i]);
    double fi = viscous[i] * dq[i];
    fi += coulomb[i] * sg;
    if (has_stribeck) {
      double e = std::abs(dq[i]);
      e *= neg_inv_vs[i];
      e = std::exp(e);
      e *= stribeck[i];
      e *= sg;
      fi += e;
    }
    f[i] = fi;
  }
}

Idx Plant::sticking(const Vec& dq) const {
  // JointFriction.sticking: |q̇_i| < v_th with dry friction (stick_slip only)
  Idx out;
  if (!stick_slip) return out;
  for (int i = 0; i < n; ++i)
    if (std::abs(dq[i]) < stick_velocity && breakaway[i] > 0) out.push_back(i);
  return out;
}

Mat Plant::mass_matrix(const Vec& q) {  // TruePlant.mass_matrix: symmetric, scaled
  pinocchio::crba(dyn->model, dyn->data, q);
  Mat M = dyn->data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  if (u_mass != 0.0) M *= 1.0 + u_mass;
  return M;
}

namespace {

// stiction.py::RELEASE: τ of the release test λ_min(S_r) ≤ τ λ_max(A M⁻¹ Aᵀ)
constexpr double RELEASE = 1e-10;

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

// stiction.py::solve_sticking: (q̈, λ) with the held joints' q̈_s = −2α q̇_s given and the free
// joints f solving M_ff q̈_f = r_f − M_fs q̈_s + A_fᵀλ, A_f q̈_f = γ − A_s q̈_s; a held joint whose
// stiction torque f_s = (M q̈ − r − Aᵀλ)_s exceeds the break-away level slips, and one is
// released while λ_min(A_f M_ff⁻¹ A_fᵀ) ≤ RELEASE · λ_max(A M⁻¹ Aᵀ)
void solve_sticking(const Mat& M, const Vec& b, const Mat& A, const Vec& gamma, const Vec& dq,
                    Idx held, const Vec& breakaway, double alpha, Vec& ddq, Vec& lam) {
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
    if (m && ns && !(nf && extreme_eigenvalues(S_r).first > RELEASE * scale)) {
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

}  // namespace

namespace {

// friction.py::TangentialFriction._normal_part without a constant normal: N = A J_p⁺
// (cartesian_normals: the minimum-norm solution of N J_p = A, singular values ≤ 1e-12 σ₁
// dropped as LAPACK dgelss does), then N₀ (N₀ᵀṗ)/‖N₀‖² (m = 1) or N⁺ (N ṗ) (np.linalg.pinv)
Vec3 normal_part(const Mat& Jp, const Mat& A, const Vec3& pdot) {
  Eigen::JacobiSVD<Mat> svd(Mat(Jp.transpose()), Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(1e-12);
  const Mat N = Mat(svd.solve(Mat(A.transpose()))).transpose();  // m × 3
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
    const Vec3 r = kin->data.oMf[tangential_frame].rotation() * tangential_point;
    w.P3.noalias() = Jf.topRows<3>() - skew(r) * Jf.bottomRows<3>();
    Jp = w.P3;
  }
  const Vec3 pdot = Jp * dq;
  const Vec3 pn = tangential_constant_normal ? Vec3(tangential_n * tangential_n.dot(pdot))
                                             : normal_part(Jp, *A, pdot);
  const Vec3 w = tangential_normal_dir ? pn : Vec3(pdot - pn);
  const double nw = std::sqrt(w.dot(w));
  const double denom = nw > t_coulomb_band ? nw : t_coulomb_band;  // max(‖w‖, ε)
  const double gain = t_viscous + (denom > 0.0 ? t_coulomb / denom : 0.0);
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
  if (has_friction) {
    friction_torque(dq, f);
    any = true;
  }
  if (has_tangential) {
    Vec& ft = w.ft;
    tangential_torque(dq, A, ft);
    if (any)
      f += ft;
    else
      f = ft;
    any = true;
  }
  if (has_disturbance) {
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
  const Vec& nle = pinocchio::nonLinearEffects(dyn->model, dyn->data, q, dq);
  if (u_coriolis == u_gravity) {
    if (u_coriolis != 0.0)
      b = (1.0 + u_coriolis) * nle;
    else
      b = nle;
    return;
  }
  const Vec& g = pinocchio::computeGeneralizedGravity(dyn->model, dyn->data, q);
  b = (1.0 + u_coriolis) * (nle - g) + (1.0 + u_gravity) * g;
}

PlantSolution Plant::solve(double t, const Vec& q, const Vec& dq, const Vec& tau) {
  PlantSolution sol;
  solve(t, q, dq, tau, sol);
  return sol;
}

void Plant::solve(double t, const Vec& q, const Vec& dq, const Vec& tau, PlantSolution& sol) {
  // TruePlant.solve (the "kkt" solver; _solve_single for m = 1), into sol; the intermediate
  // vectors in the scratch buffers w (the same expressions, no allocation)
  kin->configure(q, &dq, false);
  Values& values = w.values;
  constraint->evaluate(*kin, q, &dq, t, true, values);
  Vec &extra = w.extra, &b0 = w.b0;
  external_forces(q, dq, t, &values.A, extra);
  bias(q, dq, b0);
  const Idx stuck = sticking(dq);
  if (!stuck.empty()) {  // TruePlant._solve_stuck
    sol.phi = values.phi;
    const Vec phi_dot = values.A * dq + values.phi_t;
    const Vec gamma = -values.drift - two_alpha * phi_dot - beta_sq * values.phi;
    solve_sticking(mass_matrix(q), tau - b0 - extra, values.A, gamma, dq, stuck, breakaway,
                   stick_alpha, sol.ddq, sol.lam);
    return;
  }
  pinocchio::crba(dyn->model, dyn->data, q);  // fills the upper triangle
  Eigen::LLT<Mat, Eigen::Upper>& llt = w.llt;
  if (u_mass != 0.0) {
    Mat& M = w.M;
    M = dyn->data.M;
    M *= 1.0 + u_mass;
    llt.compute(M);
  } else {
    llt.compute(dyn->data.M);  // (LLT copies it)
  }
  if (llt.info() != Eigen::Success)
    throw CoreError("LinAlgError",
                    "the true mass matrix is not positive definite at q = " + rounded(q, 17));
  const Mat& A = values.A;
  sol.phi = values.phi;
  Vec& rhs_b = w.rhs_b;
  rhs_b = tau - b0 - extra;
  Vec& b = w.b;
  if (m == 1) {
    Vec& a = w.a;
    a = A.row(0).transpose();
    const double phi_dot = a.dot(dq) + values.phi_t[0];
    const double gamma = -values.drift[0] - two_alpha * phi_dot - beta_sq * values.phi[0];
    b = llt.solve(rhs_b);
    Vec& x_a = w.x_a;
    x_a = llt.solve(a);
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
  b = llt.solve(rhs_b);
  w.At = A.transpose();
  Mat& XA = w.XA;
  XA = llt.solve(w.At);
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
  // err ≤ ONE_STEP (the usual case after a step): one Gauss–Newton step, always (the move
  // −A⁺φ is continuous in φ); above it, steps until err ≤ projection_tol
  if (m == 1 && err <= ONE_STEP) {  // scalar A Aᵀ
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
  if (err <= ONE_STEP) {
    gn_step();
  } else {
    for (int i = 0; i < projection_iterations; ++i) {
      if (!(err > projection_tol)) break;
      gn_step();
      static_values(q);
      err = max_abs(values.phi);
    }
    if (err > projection_tol)
      throw CoreError("ProjectionError",
                      constraint->name + ": projection onto the true constraint did not " +
                          "converge at t = " + fmt("%g", t) + ": |φ| = " + fmt("%.3g", err) +
                          " after " + std::to_string(projection_iterations) +
                          " Gauss-Newton steps");
  }
  const Mat& A = values.A;
  const Vec r = A * dq + values.phi_t;
  dq = dq - A.transpose() * solve_spd(A * A.transpose(), r);
}

// --- the closed loop ---------------------------------------------------------------------------

void Run::draw_noise() {  // ClosedLoop.draw_noise: the next draw, held until the next call
  if (!has_noise) return;
  if (noise_next >= noise_draws.rows())
    throw CoreError("SimulationError", "the run needs more measurement-noise draws than the " +
                                           std::to_string(noise_draws.rows()) + " it was given");
  const auto row = noise_draws.row(noise_next++);
  w.nz_q = row.head(n).transpose();
  w.nz_dq = row.segment(n, n).transpose();
  w.nz_lam = row.tail(m).transpose();
}

void Run::control(double t, const Vec& q, const Vec& dq, const Vec& xc, ControlOutput& out) {
  // ClosedLoop._control: q, q̇ = q + n_q, q̇ + n_q̇ when there is noise
  if (!has_noise) {
    law->compute(t, q, dq, xc, out);
    return;
  }
  w.q_meas = q + w.nz_q;
  w.dq_meas = dq + w.nz_dq;
  law->compute(t, w.q_meas, w.dq_meas, xc, out);
}

void Run::rhs(double t, const Vec& X, bool is_held, Eval& ev, Vec& dX) {
  // ClosedLoop.rhs, into dX
  Vec &q = w.q, &dq = w.dq;
  q = X.head(n);
  dq = X.segment(n, n);
  if (is_held) {
    ev.held = &held;  // read in place: no copy of the held output per evaluation
  } else {
    ev.held = nullptr;
    w.xc = X.segment(2 * n, nc);
    control(t, q, dq, w.xc, ev.out);
  }
  PlantSolution& sol = w.sol;
  plant->solve(t, q, dq, ev.output().tau, sol);
  ev.lam = sol.lam;
  if (nl)
    ev.lam_meas = X.segment(2 * n + nc, nl);  // the sensor's state λ_s
  else
    ev.lam_meas = sol.lam;
  if (has_noise) ev.lam_meas += w.nz_lam;  // lam_meas + n_λ
  ev.phi = sol.phi;
  dX.resize(X.size());
  dX.head(n) = dq;
  dX.segment(n, n) = sol.ddq;
  if (nc) {
    if (is_held) {
      dX.segment(2 * n, nc).setZero();
    } else {
      law->derivative(ev.out, ev.lam_meas, w.dxc);
      dX.segment(2 * n, nc) = w.dxc;
    }
  }
  if (nl)  // ForceLowPass.derivative: ω_c (λ − λ_s)
    dX.segment(2 * n + nc, nl) = lowpass_omega * (sol.lam - X.segment(2 * n + nc, nl));
}

void Run::sample(double t, Vec& X, double period) {
  // ClosedLoop.sample: zero-order hold, x_c ← x_c + T ẋ_c (X in place)
  w.q = X.head(n);
  w.dq = X.segment(n, n);
  w.xc = X.segment(2 * n, nc);
  control(t, w.q, w.dq, w.xc, held);
  if (!nc) return;
  Eval& ev = w.ev_sample;
  rhs(t, X, true, ev, w.dXs);
  law->derivative(held, ev.lam_meas, w.dxc);
  X.segment(2 * n, nc) = X.segment(2 * n, nc) + period * w.dxc;
}

void Run::step(double t, const Vec& X, double h, const Vec& first, bool is_held, Vec& out) {
  // integrator.py: RK4.step, RK2.step, SemiImplicitEuler.step (out must not alias X)
  Eval& ev = w.ev_step;
  Vec& Xs = w.Xs;
  if (opt.integrator == Integrator::rk4) {
    const Vec& k1 = first;
    Vec &k2 = w.k2, &k3 = w.k3, &k4 = w.k4;
    Xs = X + (0.5 * h) * k1;
    rhs(t + 0.5 * h, Xs, is_held, ev, k2);
    Xs = X + (0.5 * h) * k2;
    rhs(t + 0.5 * h, Xs, is_held, ev, k3);
    Xs = X + h * k3;
    rhs(t + h, Xs, is_held, ev, k4);
    out = X + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    return;
  }
  if (opt.integrator == Integrator::rk2) {
    Vec& k2 = w.k2;
    Xs = X + (0.5 * h) * first;
    rhs(t + 0.5 * h, Xs, is_held, ev, k2);
    out = X + h * k2;
    return;
  }
  out = X + h * first;
  out.head(n) = X.head(n) + h * out.segment(n, n);
}

int Run::row_size() const {
  // t, q, dq, lam, lam_d, q1d, dq1d, tau, theta_hat, e_m, s, e_f, phi, lam_meas, v_a
  const int n1 = n - m, r = law->r;
  const int ext = law->computed_torque                        ? m       // lam_int
                  : law->force_extension == ForceExtension::integral        ? m       // force_integral
                  : law->force_extension == ForceExtension::normal_adaptive ? m + r   // η, θ̂_n
                                                              : 0;
  return 1 + n + n + m + m + n1 + n1 + n + r + n1 + n1 + m + m + m + n1 + ext;
}

void Run::append_row(double t, const Vec& X, const Eval& ev) {
  // ClosedLoop.row: the references from the law when it evaluated them at this t
  const ControlOutput& o = ev.output();
  const Vec *q1d = &o.q1d, *dq1d = &o.dq1d, *lam_d = &o.lam_d;
  if (o.t != t) {
    law->q1d.value(t, w.q1d, w.dq1d, w.s1);
    law->lambda_d.value(t, w.lam_d, w.s1, w.s2);
    q1d = &w.q1d, dq1d = &w.dq1d, lam_d = &w.lam_d;
  }
  take(X, plant->constraint->q1, w.q1);  // q1 of q = X[:n]
  Vec& e_m = w.e_m;
  e_m = *q1d - w.q1;
  auto put = [&](const double* v, Eigen::Index size) { rows.insert(rows.end(), v, v + size); };
  auto put_vec = [&](const Vec& v) { put(v.data(), v.size()); };
  rows.push_back(t);
  put(X.data(), n);      // q
  put(X.data() + n, n);  // q̇
  put_vec(ev.lam);
  put_vec(*lam_d);
  put_vec(*q1d);
  put_vec(*dq1d);
  put_vec(o.tau);
  put_vec(o.theta_hat);
  put_vec(e_m);
  put_vec(o.s);
  put_vec(o.e_f);
  put_vec(ev.phi);
  put_vec(ev.lam_meas);
  put_vec(o.v_a);
  // the extension's signals (law.py: force_integral; normal_feedforward, theta_hat_normal)
  if (law->computed_torque) {
    put_vec(o.eta);  // lam_int
  } else {
    if (law->force_extension == ForceExtension::integral || law->force_extension == ForceExtension::normal_adaptive)
      put_vec(o.eta);
    if (law->force_extension == ForceExtension::normal_adaptive) put_vec(o.theta_n);
  }
  ++n_rows;
}

std::string Run::problem(const Vec& first, const Eval& ev) const {  // closed_loop._problem
  if (!finite(first) || !finite(ev.lam)) return "the accelerations or λ are not finite";
  const double resid = max_abs(ev.phi);
  if (!(resid <= opt.max_residual))
    return "|φ_true| = " + fmt("%.3g", resid) + " exceeds max_residual = " +
           fmt("%g", opt.max_residual);
  const double peak = max_abs(ev.output().tau);
  if (!(peak <= opt.max_torque))
    return "|τ| = " + fmt("%.3g", peak) + " exceeds max_torque = " + fmt("%g", opt.max_torque);
  return "";
}

long Run::advance(long max_steps) {
  // closed_loop.run's loop body; stops after max_steps steps, at the end or at a failure
  const double h = opt.step;
  const double period = opt.per_sample * h;
  long taken = 0;
  try {
    while (!done && taken < max_steps) {
      t = opt.t0 + k * h;
      if (!finite(X)) {
        status = "diverged", message = "the state is not finite (NaN or infinity)";
        done = true;
        break;
      }
      const bool is_held = opt.per_sample > 0;
      if (is_held && k % opt.per_sample == 0 && k < opt.n_steps) {
        draw_noise();
        sample(t, X, period);
      } else if (!is_held) {
        draw_noise();
      }
      Eval& ev = w.ev;
      Vec& first = w.first;
      rhs(t, X, is_held, ev, first);
      const bool last = k == opt.n_steps;
      const std::string prob = problem(first, ev);
      if (!prob.empty() || last || k % opt.log_every == 0) append_row(t, X, ev);
      if (!prob.empty()) {
        status = "diverged", message = prob;
        done = true;
        break;
      }
      if (last) {
        done = true;
        break;
      }
      step(t, X, h, first, is_held, w.next);
      X.swap(w.next);
      ++k;
      ++taken;
      if (opt.project_every_step && finite(X)) {
        Vec &q = w.pq, &dq = w.pdq;
        q = X.head(n);
        dq = X.segment(n, n);
        plant->project(q, dq, opt.t0 + k * h);
        X.head(n) = q;
        X.segment(n, n) = dq;
      }
    }
  } catch (const CoreError& exc) {
    status = exc.kind, message = exc.what();
    done = true;
  } catch (const std::exception& exc) {
    status = "RuntimeError", message = exc.what();
    done = true;
  }
  return taken;
}

}  // namespace hfcore
