// The constraint part: a frame point on a surface h(p, t) = 0 (constraints/frame_point.py::
// FrameConstraint) with the ψ solver of constraints/psi.py::ManifoldSolver and the velocity map
// of constraints/state.py (constraint.cpp). The surface is a kind (kinds/: one file per kind).
#pragma once

#include "kinematics.hpp"
#include "signal.hpp"

namespace hfcore {

// φ, A, ∂φ/∂t, Ȧ, drift at one state (constraints/constraint.py::ConstraintValues).
struct Values {
  Vec phi, phi_t, drift;
  Mat A, A_dot;
  bool rates = false;
};

// J, v of eq. (2) (constraints/state.py::VelocityMap); inv is A2⁻¹ (1×1 when m = 1).
struct VelocityMap {
  Mat J;
  Vec v;
  Mat inv;
  double cond = 1.0;
};

// The surface's motion c_m(t), ċ_m, c̈_m at one instant (constraints/motion.py).
struct MotionAt {
  const Vec& d;
  const Vec& dd;
  const Vec& ddd;
};

// A surface kind: h(p, t), G = ∂h/∂p, ∂h/∂t, ∂²h/∂t² of its Python class (PlaneConstraint,
// LineConstraint, ...). A kind lives in one file, kinds/<kind>.hpp: its parameter struct (the
// fields of its record, in Serialize) and its Surface; bind/constraint.cpp registers it by name
// in one line (add_kind<...>("<kind>")). A φ of more than p (other frames, q: the expression
// kind) says so in whole_state() and computes φ, A, ∂φ/∂t, Ȧ, drift itself (state_values).
class Surface {
 public:
  virtual ~Surface() = default;
  virtual int rows() const = 0;  // m
  // (h, G, ∂h/∂t) at p (the kind's _residual); motion is null at rest; ``who`` names the
  // constraint in an error
  virtual void residual(const Vec3& p, const MotionAt* motion, const std::string& who, Vec& h,
                        Mat& G, Vec& h_t) const = 0;
  // ∂²h/∂t² of a moving surface (the kind's _h_tt), for a G constant in p
  virtual void h_tt(const MotionAt& motion, Vec& out) const = 0;
  // a G that varies with p (the sphere): Ȧ and the drift are the kind's own (its _rates)
  virtual bool varying_gradient() const { return false; }
  virtual void rates(const Vec3& p, const Mat& Jp, const Mat& Jdp, const Vec& dq, const Mat& G,
                     const MotionAt* motion, Values& v) const {
    (void)p, (void)Jp, (void)Jdp, (void)dq, (void)G, (void)motion, (void)v;
  }
  // a φ of more than p: (φ, A, ∂φ/∂t) and, when A_dot is given, (Ȧ, drift) from the contact
  // point's p, J_p, J̇_p and ``kin`` (configured at q; other_frames(): the kind reads other
  // frames' Jacobians from it, so the joint Jacobians must be computed)
  virtual bool whole_state() const { return false; }
  virtual bool other_frames() const { return false; }
  virtual void state_values(Kinematics& kin, const Vec3& p, const Mat& Jp, const Mat* Jdp,
                            const Vec& q, const Vec* dq, double t, Vec& phi, Mat& A, Vec& phi_t,
                            Mat* A_dot, Vec* drift) const {
    (void)kin, (void)p, (void)Jp, (void)Jdp, (void)q, (void)dq, (void)t, (void)phi, (void)A;
    (void)phi_t, (void)A_dot, (void)drift;
  }
};

// FrameConstraint's fields (its record): the contact point, the partition q = (q1, q2), the ψ
// solver's settings (curvature_bound NaN: None) and the surface's motion (empty: at rest).
struct ConstraintParams {
  std::string name, frame;
  Vec3 local_point;
  Idx q1, q2;
  double max_condition, newton_tol, curvature_bound;
  int newton_max_iter;
  Signal motion;
  HFCORE_SERIALIZE(name, frame, local_point, q1, q2, max_condition, newton_tol, curvature_bound,
                   newton_max_iter, motion)
};

class Constraint {
 public:
  // the constraint on the robot of ``kin`` (the robot.data that residual() computes into)
  Constraint(const ConstraintParams& params, std::unique_ptr<const Surface> surface,
             std::shared_ptr<Kinematics> kin);
  const ConstraintParams p;
  const std::unique_ptr<const Surface> surface;
  const std::shared_ptr<Kinematics> residual_kin;
  // derived once: n = nv, m = the surface's rows, the frame's id, an offset contact point,
  // a moving surface, and (m = 1) the one q2 index
  const int n, m, frame_id;
  const bool has_offset, moving;
  std::string kind;  // the kind's name (set by the binding that built it)
  int single_q2() const { return m == 1 ? p.q2[0] : -1; }

  // FrameConstraint.evaluate (from a configured Kinematics) and .residual (its own data)
  Values evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t, bool need_rates) const;
  void evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t, bool need_rates,
                Values& v) const;  // the same into v (the hot path: no allocation)
  void residual(const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const;
  // the same on ``kin``, configured at q for every joint (computeJointJacobians: the placements
  // of all the bodies, which a caller then reads at q without computing them again)
  void residual(Kinematics& kin, const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const;
  // psi.py::ManifoldSolver._newton; returns false in ``phi_valid`` when the step was certified
  struct Root {
    Vec q, phi, phi_t;
    Mat A;
    bool phi_valid = true;
  };
  // (``first_kin``: the first evaluation, at q0, on it, configured at q0 for every joint)
  void newton(const Vec& q0, double t, const Idx& idx, const char* what, const Vec& where,
              Values* first, Root& root, Kinematics* first_kin = nullptr) const;
  double certified_step_squared(bool square) const;
  // φ evaluations (residual calls) of newton and psi_from_state since construction: Newton's,
  // and psi_from_state's one at a q_m certified without one; a caller counts a solve's
  // evaluations by the difference (the C++ floor lists those of a compiled step)
  long newton_evaluations() const { return w.evaluations; }
  // psi.py::ManifoldSolver.psi_from_state: (q_m, at_q, at_q_m); ``at_q_kin``: at_q evaluated
  // on it (left configured at the measured q, every joint: the law's regressor reads it)
  void psi_from_state(const Vec& q, double t, Vec& q_m, Values& at_q, Values& at_q_m,
                      Kinematics* at_q_kin = nullptr) const;
  // Constraint.evaluate / Constraint.state at (q, q̇, t) on a fresh Kinematics (for tests)
  Values evaluate_at(const Vec& q, const Vec* dq, double t) const;
  // state.py::velocity_map, velocity_map_rate, velocity_drift_rate
  VelocityMap velocity_map(const Mat& A, const Vec& phi_t, const Vec& q) const;
  void velocity_map(const Mat& A, const Vec& phi_t, const Vec& q, VelocityMap& vm) const;
  Mat velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J) const;
  void velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J, Mat& Jd) const;
  Vec velocity_drift_rate(const Mat& inv, const Mat& A_dot, const Vec& v, const Vec& dq,
                          const Vec& drift) const;

 private:
  // residual on kin (``all_joints``: configured at q for every joint, else its frame's only)
  void residual_on(Kinematics& kin, bool all_joints, const Vec& q, double t, Vec& phi, Mat& A,
                   Vec& phi_t) const;
  // the surface's (h, G, ∂h/∂t) at p, t, the motion memoised per instant (MotionSignal's memo)
  void surface_at(const Vec3& p, double t, Vec& h, Mat& G, Vec& h_t) const;
  void motion_at(double t) const;  // w.motion_d, _dd, _ddd at t (memoised per instant)
  // Scratch buffers of the hot path, sized at the first call and reused (a Constraint is used
  // by one run at a time; the results the methods return never alias them).
  struct Work {
    double motion_t = NaN;
    long evaluations = 0;    // newton_evaluations()
    Vec motion_d, motion_dd, motion_ddd;
    Mat6x Jf, Jfd;           // evaluate / residual: the frame Jacobians
    Mat G, Jp, Jdp;          // evaluate: ∂h/∂p, J_p, J̇_p
    Mat3x P3, P3d;           // evaluate: B J_f, B J̇_f (offset point)
    Vec htt;
    Mat Gr;                  // residual: ∂h/∂p
    Vec q, phi, phi_t, trial, phi_trial, phi_t_trial, step, inv_phi;  // newton
    Mat A, A_trial, A2, inv;
    Root root;               // psi_from_state's
    Eigen::RowVectorXd row;  // velocity_map_rate: Ȧ J
  };
  mutable Work w;
};

}  // namespace hfcore
