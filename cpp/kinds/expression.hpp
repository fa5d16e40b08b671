// The expression kind (constraints/expression.py::ExpressionConstraint): φ = f(z; θ) with
// z = (p, p_b, ..., q, t), its derivatives g = ∂f/∂z and h = (∂²f/∂z²) ż generated as C
// (constraints/codegen.py) and called through plain function pointers (their addresses come
// from ctypes as integers). The chain rule on the frame Jacobians J_f and their rates J̇_f:
//   A = Σ_f g_f J_f + g_q,  ∂φ/∂t = g_t,  Ȧ = Σ_f (h_f J_f + g_f J̇_f) + h_q,
//   drift = hᵀ ż + Σ_f g_f J̇_f q̇,  ż = (J_y q̇, q̇, 1).
// φ reads more than the contact point (other frames, q), so the kind computes φ, A and the
// rates itself (Surface::whole_state), on the Kinematics facade and into its scratch buffers.
#pragma once

#include <cstdint>

#include "../constraint.hpp"

namespace hfcore {

struct ExpressionParams {
  std::uintptr_t values_address = 0;  // codegen.py's <name>_values(z, th, out): out = [φ, g]
  std::uintptr_t rates_address = 0;   // <name>_rates(z, dz, th, out): out = [φ, g, h]
  int m = 0;                          // rows of φ
  int inputs = 0;                     // N = dim z = 3 + 3 k + n + 1
  Idx frame_ids;                      // the k other frames whose positions follow p in z
  bool uses_q = false;                // f depends on q (its g_q columns are added to A)
  Vec theta;                          // the parameters θ (the nominal's or the true values)
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, values_address), HFCORE_FIELD(a, rates_address), HFCORE_FIELD(a, m);
    HFCORE_FIELD(a, inputs), HFCORE_FIELD(a, frame_ids), HFCORE_FIELD(a, uses_q);
    HFCORE_FIELD(a, theta);
  }
};

class ExpressionSurface final : public Surface {
 public:
  using ValuesFn = void (*)(const double*, const double*, double*);
  using RatesFn = void (*)(const double*, const double*, const double*, double*);

  explicit ExpressionSurface(const ExpressionParams& params)
      : p(params),
        values_fn(reinterpret_cast<ValuesFn>(params.values_address)),
        rates_fn(reinterpret_cast<RatesFn>(params.rates_address)),
        k(int(params.frame_ids.size())),
        n(params.inputs - 4 - 3 * int(params.frame_ids.size())),
        qz(3 + 3 * int(params.frame_ids.size())) {
    if (values_fn == nullptr || rates_fn == nullptr)
      throw std::invalid_argument("expression: the derivative functions' addresses are null");
    if (p.m < 1 || n < 1)
      throw std::invalid_argument("expression: m ≥ 1 rows and inputs = 3 + 3 k + n + 1 needed");
    w.Jb.resize(k);
    w.Jbd.resize(k);
    w.z.resize(p.inputs);
    w.dz.resize(p.inputs);
    w.out.resize(p.m + 2 * p.m * p.inputs);  // [φ, g] (values) or [φ, g, h] (rates): one size
    w.a.resize(3 + 3 * k);                   // J̇_f q̇ of every frame f
  }
  const ExpressionParams p;
  const ValuesFn values_fn;
  const RatesFn rates_fn;
  const int k, n, qz;  // other frames, joints, where q starts in z

  int rows() const override { return p.m; }
  bool whole_state() const override { return true; }
  bool other_frames() const override { return k > 0; }
  void residual(const Vec3&, const MotionAt*, const std::string&, Vec&, Mat&,
                Vec&) const override {
    throw std::logic_error("expression: φ is no surface in p alone (state_values computes it)");
  }
  void h_tt(const MotionAt&, Vec&) const override {
    throw std::logic_error("expression: φ is no surface in p alone (state_values computes it)");
  }

  void state_values(Kinematics& kin, const Vec3& x, const Mat& Jp, const Mat* Jdp, const Vec& q,
                    const Vec* dq, double t, Vec& phi, Mat& A, Vec& phi_t, Mat* A_dot,
                    Vec* drift) const override {
    // ExpressionConstraint.evaluate (and .residual: A_dot null). m, 3, k and n are small, so
    // every product is a plain loop over the column-major J's and the row-major g, h (Eigen's
    // dynamic-size expressions cost more in their size checks and dispatch than the sums);
    // every temporary is a scratch buffer of w, sized once in the constructor
    if (int(q.size()) != n)
      throw std::invalid_argument("expression: q has " + std::to_string(q.size()) +
                                  " entries, the generated functions " + std::to_string(n));
    const bool rates = A_dot != nullptr && Jdp != nullptr && dq != nullptr;
    const int m = p.m, N = p.inputs;
    double* z = w.z.data();
    // z = (p, p_b, ..., q, t) (ExpressionConstraint._fill)
    z[0] = x[0], z[1] = x[1], z[2] = x[2];
    for (int j = 0; j < k; ++j) {
      kin.frame_jacobian(p.frame_ids[j], w.Jb[j]);  // (sets the frame's placement)
      const Vec3 pb = kin.frame_translation(p.frame_ids[j]);
      z[3 + 3 * j] = pb[0], z[4 + 3 * j] = pb[1], z[5 + 3 * j] = pb[2];
      if (rates) kin.frame_jacobian_dot(p.frame_ids[j], w.Jbd[j]);
    }
    for (int c = 0; c < n; ++c) z[qz + c] = q[c];
    z[N - 1] = t;
    const double* out = w.out.data();
    const double* G = out + m;  // g, row-major m × N
    phi.resize(m);
    phi_t.resize(m);
    A.resize(m, n);
    if (!rates) {
      values_fn(z, p.theta.data(), w.out.data());
      for (int i = 0; i < m; ++i) phi[i] = out[i], phi_t[i] = G[i * N + N - 1];
      chain(G, Jp.data(), A.data());  // A = Σ_f g_f J_f + g_q
      return;
    }
    // ż = (J_p q̇, J_b q̇, ..., q̇, 1)
    double* dz = w.dz.data();
    const double* v = dq->data();
    times_dq(Jp.data(), 3, v, dz);
    for (int j = 0; j < k; ++j) times_dq(w.Jb[j].data(), 6, v, dz + 3 + 3 * j);
    for (int c = 0; c < n; ++c) dz[qz + c] = v[c];
    dz[N - 1] = 1.0;
    rates_fn(z, dz, p.theta.data(), w.out.data());
    const double* H = G + m * N;  // h, row-major m × N
    for (int i = 0; i < m; ++i) phi[i] = out[i], phi_t[i] = G[i * N + N - 1];
    chain(G, Jp.data(), A.data());
    A_dot->resize(m, n);
    drift->resize(m);
    double* Ad = A_dot->data();
    chain(H, Jp.data(), Ad);  // Ȧ = Σ_f (h_f J_f + g_f J̇_f) + h_q
    add_chain(G, 0, Jdp->data(), 3, Ad);
    for (int j = 0; j < k; ++j) add_chain(G, 3 + 3 * j, w.Jbd[j].data(), 6, Ad);
    // drift = hᵀ ż + Σ_f g_f J̇_f q̇
    double* a = w.a.data();
    times_dq(Jdp->data(), 3, v, a);
    for (int j = 0; j < k; ++j) times_dq(w.Jbd[j].data(), 6, v, a + 3 + 3 * j);
    for (int i = 0; i < m; ++i) {
      const double* h = H + i * N;
      const double* g = G + i * N;
      double s = 0.0;
      for (int l = 0; l < N; ++l) s += h[l] * dz[l];
      double e = 0.0;
      for (int l = 0; l < qz; ++l) e += g[l] * a[l];
      (*drift)[i] = s + e;
    }
  }

 private:
  // y (the first 3 rows of J q̇) of a column-major J with ``ld`` rows
  void times_dq(const double* J, int ld, const double* v, double* y) const {
    double y0 = 0.0, y1 = 0.0, y2 = 0.0;
    for (int c = 0; c < n; ++c) {
      const double* Jc = J + ld * c;
      y0 += Jc[0] * v[c], y1 += Jc[1] * v[c], y2 += Jc[2] * v[c];
    }
    y[0] = y0, y[1] = y1, y[2] = y2;
  }
  // out (m × n, column-major) = Σ_f R_f J_f + R_q for R = g or h (row-major m × N)
  // (ExpressionConstraint._chain)
  void chain(const double* R, const double* Jp, double* out) const {
    for (int c = 0; c < n; ++c) {
      const double* J = Jp + 3 * c;
      for (int i = 0; i < p.m; ++i) {
        const double* r = R + i * p.inputs;
        double s = r[0] * J[0] + r[1] * J[1] + r[2] * J[2];
        for (int j = 0; j < k; ++j) {
          const double* Jb = w.Jb[j].data() + 6 * c;
          const double* rb = r + 3 + 3 * j;
          s += rb[0] * Jb[0] + rb[1] * Jb[1] + rb[2] * Jb[2];
        }
        if (p.uses_q) s += r[qz + c];
        out[i + p.m * c] = s;
      }
    }
  }
  // out += R_{·, col..col+2} J (the first 3 rows of a column-major J with ``ld`` rows)
  void add_chain(const double* R, int col, const double* J, int ld, double* out) const {
    for (int c = 0; c < n; ++c) {
      const double* Jc = J + ld * c;
      for (int i = 0; i < p.m; ++i) {
        const double* r = R + i * p.inputs + col;
        out[i + p.m * c] += r[0] * Jc[0] + r[1] * Jc[1] + r[2] * Jc[2];
      }
    }
  }
  // Scratch buffers (a Surface is used by one run at a time, as Constraint::Work)
  struct Work {
    Vec z, dz, out, a;
    std::vector<Mat6x> Jb, Jbd;
  };
  mutable Work w;
};

}  // namespace hfcore
