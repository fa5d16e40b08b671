// The expression kind (constraints/expression.py::ExpressionConstraint) in the compiled core:
// φ = f(p, p_b, ..., q, t; θ) whose derivatives are generated C functions
// (constraints/codegen.py), called here through plain function pointers.
#pragma once

#include "core.hpp"

namespace hfcore {

struct Kinematics;

// codegen.py's ``<name>_values(z, th, out)``: out = [φ, g] and ``<name>_rates(z, dz, th, out)``:
// out = [φ, g, h], g = ∂f/∂z and h = (∂²f/∂z²) ż row-major (m × N).
using ExpressionValuesFn = void (*)(const double*, const double*, double*);
using ExpressionRatesFn = void (*)(const double*, const double*, const double*, double*);

struct ExpressionKind {
  ExpressionValuesFn values = nullptr;
  ExpressionRatesFn rates = nullptr;
  int m = 0, size = 0, n = 0;  // rows, N = dim z, joints
  Idx frame_ids;               // the other frames whose positions are in z (after p)
  bool uses_q = false;         // f depends on q (its g_q columns are added to A)
  Vec theta;                   // the parameters θ
  // ExpressionConstraint.evaluate from the contact point's p, J_p, J̇_p (nullptr: no rates)
  void evaluate(Kinematics& kin, const Vec3& p, const Mat& Jp, const Mat* Jdp, const Vec& q,
                const Vec* dq, double t, Values& v) const;
  // ExpressionConstraint.residual: (φ, A, ∂φ/∂t) at (q, t) on ``kin`` (its own data)
  void residual(Kinematics& kin, int frame_id, bool has_offset, const Vec3& local_point,
                const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const;
  // Scratch buffers (one run at a time, as Constraint::Work)
  struct Work {
    Vec z, dz, out;
    std::vector<Mat6x> Jb, Jbd;
    Mat6x Jf;
    Mat Jp, G, H;
  };
  mutable Work w;

 private:
  void chain(const Mat& G, const Mat& Jp, Mat& A) const;  // Σ_f G_f J_f + G_q
  void fill(Kinematics& kin, const Vec3& p, const Vec& q, double t, bool with_rates) const;
};

}  // namespace hfcore
