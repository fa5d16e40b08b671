// The plant part: the true robot on the true constraint (simulation/plant.py::TruePlant) with
// joint friction and stiction (friction.py::JointFriction, stiction.py), surface friction
// (friction.py::TangentialFriction) and a signal disturbance (disturbance.py::SignalDisturbance)
// (plant.cpp, stiction.cpp).
#pragma once

#include <optional>

#include "cholesky.hpp"
#include "constraint.hpp"

namespace hfcore {

enum class FrictionModel { sign, stick_slip };  // friction.py::FRICTION_MODELS
HFCORE_ENUM_NAMES(FrictionModel, "friction model", "sign", "stick_slip");
enum class SurfaceDirection { tangent, normal };  // friction.py::SURFACE_DIRECTIONS
HFCORE_ENUM_NAMES(SurfaceDirection, "surface friction direction", "tangent", "normal");

// The plant's own numbers: the Baumgarte stabilisation φ̈ + 2α φ̇ + β² φ = 0, the projection
// (its one-step threshold: plant.py::ONE_STEP) and stiction's α and release threshold
// (TruePlant.stiction_alpha, stiction.py::RELEASE). Every value is the Python record's.
struct PlantParams {
  double baumgarte_alpha, baumgarte_beta, projection_tol, projection_one_step;
  int projection_iterations;
  double stiction_alpha, stiction_release;
  HFCORE_SERIALIZE(baumgarte_alpha, baumgarte_beta, projection_tol, projection_iterations,
                   projection_one_step, stiction_alpha, stiction_release)
};

// [plant.unstructured]: the relative errors a of M, C, g (TruePlant.unstructured).
struct UnstructuredParams {
  double mass, coriolis, gravity;
  HFCORE_SERIALIZE(mass, coriolis, gravity)
};

// [plant.friction] per joint (friction.py::JointFriction, resolved to n entries).
struct JointFrictionParams {
  Vec viscous, coulomb, stribeck_magnitude, stribeck_velocity;
  FrictionModel model;
  double stick_velocity;
  HFCORE_SERIALIZE(viscous, coulomb, stribeck_magnitude, stribeck_velocity, model, stick_velocity)
};

// [plant.tangential_friction] (friction.py::TangentialFriction, resolved: the frame, and the
// constant unit normal of a plane, empty when N = A J_p⁺ per call).
struct TangentialFrictionParams {
  double coulomb, viscous, coulomb_band;
  SurfaceDirection direction;
  std::string frame;
  Vec3 local_point;
  Vec normal;
  HFCORE_SERIALIZE(coulomb, viscous, direction, frame, local_point, coulomb_band, normal)
};

// q̈, λ, φ at one (t, q, q̇, τ) (simulation/plant.py::PlantSolution).
struct PlantSolution {
  Vec ddq, lam, phi;
};

// The scratch buffers of solve_sticking (see Constraint::Work)
struct StickingWork {
  // one factorisation per matrix (M, M_ff, S_r): each keeps its storage between calls
  Cholesky chol_M, chol_ff, chol_S;
  Vec applied, r, ddq_s;
  Mat MinvAt, S, S_r, X;
  Idx free, keep;
  std::vector<char> is_held;
};

class Plant {
 public:
  Plant(std::shared_ptr<Constraint> constraint, std::shared_ptr<Kinematics> kin,
        const PlantParams& params, const UnstructuredParams& unstructured,
        const std::optional<JointFrictionParams>& friction,
        const std::optional<TangentialFrictionParams>& tangential, const Signal& disturbance);
  // the parameters (const) ...
  const std::shared_ptr<Constraint> constraint;  // the true constraint
  const std::shared_ptr<Kinematics> kin;         // TruePlant.kinematics
  const std::shared_ptr<Kinematics> dyn;         // TruePlant._data (M, C q̇ + g)
  const PlantParams p;
  const UnstructuredParams u;
  const std::optional<JointFrictionParams> friction;
  const std::optional<TangentialFrictionParams> tangential;
  const Signal disturbance;
  // ... and the constants derived from them once (TruePlant, JointFriction, TangentialFriction
  // __init__)
  const int n, m;
  const double two_alpha, beta_sq;  // 2α, β²
  const bool has_stribeck, stick_slip;
  const Vec neg_inv_vs, breakaway;  // −1/v_s (−1 where v_s ≤ 0), F_c + F_s
  const int tangential_frame;
  const bool tangential_offset, tangential_constant_normal;
  const Vec3 tangential_n;

  Idx sticking(const Vec& dq) const;                             // JointFriction.sticking
  void sticking(const Vec& dq, Idx& out) const;                  // the same into out
  Vec friction_torque(const Vec& dq) const;                      // JointFriction.torque
  Mat mass_matrix(const Vec& q);                                 // TruePlant.mass_matrix
  Vec tangential_torque(const Vec& dq, const Mat* A = nullptr);  // TangentialFriction.torque
  // TruePlant.external_forces; A: the constraint's A at (q, t), read by surface friction
  // without a constant normal
  Vec external_forces(const Vec& q, const Vec& dq, double t, const Mat* A = nullptr);
  Vec external_forces_at(const Vec& q, const Vec& dq, double t);  // the same, kinematics first
  Vec bias(const Vec& q, const Vec& dq);                         // TruePlant._bias
  PlantSolution solve(double t, const Vec& q, const Vec& dq, const Vec& tau);  // .solve
  void project(Vec& q, Vec& dq, double t);                       // TruePlant.project
  // the same into preallocated outputs (the hot path: no allocation)
  void friction_torque(const Vec& dq, Vec& f) const;
  void tangential_torque(const Vec& dq, const Mat* A, Vec& f);
  void external_forces(const Vec& q, const Vec& dq, double t, const Mat* A, Vec& f);
  void bias(const Vec& q, const Vec& dq, Vec& b);
  void solve(double t, const Vec& q, const Vec& dq, const Vec& tau, PlantSolution& sol);

 private:
  // _bias's scalings of C q̇ + g = nle (g of dyn when the two scalings differ)
  void scaled_bias(const Vec& nle, const Vec& q, Vec& b);
  // Scratch buffers of the hot path (the Data side; see Constraint::Work)
  struct Work {
    Values values, pv;
    Vec extra, b0, rhs_b, a, b, x_a, ft, d, d1, d2, pa, Adq, phi_dot, gamma, r;
    Mat M, XA, S;
    Mat3x P3;  // tangential_torque: J_p of an offset point
    Cholesky chol;  // of the true M
    Mat Jp;
    std::vector<char> stuck;
    Idx held;      // the sticking joints (solve's and friction_torque's)
    Mat M_full;    // the stuck solve's symmetric M
    StickingWork sticking;
    double d_t = NaN;  // the disturbance at the last t (external_forces' memo)
  };
  mutable Work w;
};

// stiction.py::solve_sticking (stiction.cpp): (q̈, λ) with the held joints' q̈_s = −2α q̇_s;
// ``held`` (the sticking joints) is the caller's and is changed
void solve_sticking(const Mat& M, const Vec& b, const Mat& A, const Vec& gamma, const Vec& dq,
                    Idx& held, const Vec& breakaway, double alpha, double release, Vec& ddq,
                    Vec& lam, StickingWork& w);

}  // namespace hfcore
