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
    // ExpressionConstraint.evaluate (and .residual: A_dot null): every temporary is a scratch
    // buffer of w (z, ż and the outputs sized once, in the constructor: values and rates
    // alternate, and a resize between their sizes would allocate at every call)
    if (int(q.size()) != n)
      throw std::invalid_argument("expression: q has " + std::to_string(q.size()) +
                                  " entries, the generated functions " + std::to_string(n));
    const bool rates = A_dot != nullptr && Jdp != nullptr && dq != nullptr;
    const int m = p.m, N = p.inputs;
    // z = (p, p_b, ..., q, t) (ExpressionConstraint._fill)
    w.z.segment<3>(0) = x;
    for (int j = 0; j < k; ++j) {
      kin.frame_jacobian(p.frame_ids[j], w.Jb[j]);  // (sets the frame's placement)
      w.z.segment<3>(3 + 3 * j) = kin.frame_translation(p.frame_ids[j]);
      if (rates) kin.frame_jacobian_dot(p.frame_ids[j], w.Jbd[j]);
    }
    w.z.segment(qz, n) = q;
    w.z[N - 1] = t;
    if (!rates) {
      values_fn(w.z.data(), p.theta.data(), w.out.data());
      const RowMap G(w.out.data() + m, m, N);
      phi = w.out.head(m);
      chain(G, Jp, A);
      phi_t = G.col(N - 1);
      return;
    }
    // ż = (J_p q̇, J_b q̇, ..., q̇, 1)
    w.dz.segment<3>(0).noalias() = Jp.lazyProduct(*dq);
    for (int j = 0; j < k; ++j)
      w.dz.segment<3>(3 + 3 * j).noalias() = w.Jb[j].topRows<3>().lazyProduct(*dq);
    w.dz.segment(qz, n) = *dq;
    w.dz[N - 1] = 1.0;
    rates_fn(w.z.data(), w.dz.data(), p.theta.data(), w.out.data());
    const RowMap G(w.out.data() + m, m, N);
    const RowMap H(w.out.data() + m + m * N, m, N);
    phi = w.out.head(m);
    chain(G, Jp, A);
    phi_t = G.col(N - 1);
    chain(H, Jp, *A_dot);  // Ȧ = Σ_f (h_f J_f + g_f J̇_f) + h_q
    A_dot->noalias() += G.leftCols<3>().lazyProduct(*Jdp);
    w.v3.noalias() = Jdp->lazyProduct(*dq);  // a = Σ_f g_f J̇_f q̇
    w.a.noalias() = G.leftCols<3>().lazyProduct(w.v3);
    for (int j = 0; j < k; ++j) {
      const auto Gb = G.middleCols<3>(3 + 3 * j);
      A_dot->noalias() += Gb.lazyProduct(w.Jbd[j].topRows<3>());
      w.v3.noalias() = w.Jbd[j].topRows<3>().lazyProduct(*dq);
      w.a.noalias() += Gb.lazyProduct(w.v3);
    }
    drift->noalias() = H.lazyProduct(w.dz);  // drift = hᵀ ż + a
    *drift += w.a;
  }

 private:
  using RowMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                Eigen::RowMajor>>;
  void chain(const RowMap& G, const Mat& Jp, Mat& A) const {
    // ExpressionConstraint._chain: Σ_f G_f J_f + G_q (coefficient-based products: m, 3 and n
    // are small, and Eigen's GEMV/GEMM dispatch costs more than the sums)
    A.noalias() = G.leftCols<3>().lazyProduct(Jp);
    for (int j = 0; j < k; ++j)
      A.noalias() += G.middleCols<3>(3 + 3 * j).lazyProduct(w.Jb[j].topRows<3>());
    if (p.uses_q) A += G.middleCols(qz, n);
  }
  // Scratch buffers (a Surface is used by one run at a time, as Constraint::Work)
  struct Work {
    Vec z, dz, out, a;
    Vec3 v3;
    std::vector<Mat6x> Jb, Jbd;
  };
  mutable Work w;
};

}  // namespace hfcore
