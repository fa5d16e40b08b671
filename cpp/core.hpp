// holoforce's compiled core: the closed loop of the paper's law and the true plant, written
// against Pinocchio's C++ API. Python (holoforce/) is the reference: every function here names
// the Python function it mirrors, and tests/test_core_*.py hold the two to the same numbers
// (rfc/0008-performance.md, "The compiled core").
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace hfcore {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Vec3 = Eigen::Vector3d;
using Mat6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;  // a frame Jacobian (6 × nv)
using Idx = std::vector<int>;
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr double Inf = std::numeric_limits<double>::infinity();

// An error raised by a kernel; ``kind`` is the Python exception class the Python path raises
// there (ProjectionError, SingularPartitionError, ControlError, NonFiniteError, LinAlgError).
struct CoreError : std::runtime_error {
  std::string kind;
  CoreError(std::string k, const std::string& msg) : std::runtime_error(msg), kind(std::move(k)) {}
};

// The names the Python side gives a kind or an option, as the enums the hot path tests: the
// bindings convert each name once (from_name), so no kernel compares strings per call. The
// enumerators are in the order of their names in the tables below.
enum class SurfaceKind { plane, line, sphere, point, expression };  // the compiled kinds
enum class ProjectionKind { pomet_praly, simplified, none };  // projection.py::PROJECTIONS
enum class ForceExtension { none, integral, composite, normal_adaptive };  // LawOptions
enum class RegressorKind { paper, standard };  // paper_two_link's, or set_standard's
enum class Integrator { rk4, rk2, semi_implicit_euler };  // integrator.py::INTEGRATORS
inline constexpr const char* SURFACE_KINDS[] = {"plane", "line", "sphere", "point",
                                                "expression"};
inline constexpr const char* PROJECTION_KINDS[] = {"pomet_praly", "simplified", "none"};
inline constexpr const char* FORCE_EXTENSIONS[] = {"none", "integral", "composite",
                                                   "normal_adaptive"};
inline constexpr const char* INTEGRATORS[] = {"rk4", "rk2", "semi_implicit_euler"};

// The enumerator named ``name`` in ``names``; an unknown name is a std::invalid_argument
// (ValueError in Python) naming ``what`` and the valid names.
template <class E, std::size_t N>
E from_name(const char* const (&names)[N], const char* what, const std::string& name) {
  for (std::size_t i = 0; i < N; ++i)
    if (name == names[i]) return static_cast<E>(i);
  std::string valid;
  for (std::size_t i = 0; i < N; ++i) valid += (i ? ", '" : "'") + std::string(names[i]) + "'";
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "' (compiled: " +
                              valid + ")");
}
template <class E, std::size_t N>
const char* to_name(const char* const (&names)[N], E value) {
  return names[static_cast<std::size_t>(value)];
}

// x(t), ẋ(t), ẍ(t) of a signal: a sum of constants, sinusoids, polynomials, splines and
// piecewise cubics, element-wise (holoforce.signals Constant, Sinusoid, Polynomial, Spline,
// CubicPieces, Sum; constraints/motion.py::_compile).
struct Signal {
  struct Term {
    bool sinusoid = false;
    Vec offset, amplitude, omega, phase;  // a constant has its value in offset
    // kind BASIC: the constant or sinusoid above; POLYNOMIAL: ``coefficients`` = the rows
    // (lowest power first) of x, ẋ, ẍ (Polynomial.coefficients, .derivative_coefficients);
    // SPLINE: scipy's PPoly of a Spline (``breaks``; one (order × size) block per interval,
    // highest power first); CUBIC: CubicPieces (Horner, defined on [start, end] only, else
    // the TrajectoryError "<subject> was built for t in [start, end] s, asked at t = ...")
    enum Kind { BASIC = 0, POLYNOMIAL = 1, SPLINE = 2, CUBIC = 3 };
    int kind = BASIC;
    std::vector<Mat> coefficients;
    std::vector<double> breaks;
    double start = 0.0, end = 0.0;
    std::string subject;
    void pieces(double t, Vec& x, Vec& dx, Vec& ddx) const;  // kinds other than BASIC
  };
  int size = 0;
  std::vector<Term> terms;
  void value(double t, Vec& x, Vec& dx, Vec& ddx) const;  // no allocation once x is sized
  // value's scratch: each piecewise term's (x, ẋ, ẍ), sized at the first call
  mutable std::vector<Vec> piece_x, piece_dx, piece_ddx;
  Vec value(double t) const;  // Sinusoid.value: offset + amplitude sin(ω t + φ)
  Vec first(double t) const;  // Sinusoid.first: amplitude ω cos(ω t + φ)
};

// One robot model with its own pinocchio::Data (robot/configuration.py::Kinematics); defined in
// kinematics.hpp, so that only core.cpp and model.cpp include Pinocchio (compile time).
struct Kinematics;
// A Kinematics of the model serialised by Python's robot.model.saveToString() (model.cpp).
std::shared_ptr<Kinematics> make_kinematics(const std::string& model_text);
std::shared_ptr<Kinematics> copy_kinematics(const Kinematics& kin);
int kinematics_nv(const Kinematics& kin);
const char* pinocchio_version();  // PINOCCHIO_VERSION of the headers compiled against

// M (symmetric), g, C q̇ + g, a frame's placement, J and J̇ (the model agreement test's probe)
struct Probe {
  Mat M, J, J_dot;
  Vec g, nle;
  Vec3 translation;
  Eigen::Matrix3d rotation;
  int nq = 0;
};
Probe probe(const std::string& model_text, const Vec& q, const Vec& dq, int fid);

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

struct ExpressionKind;  // kind_expression.hpp

// A frame point on a surface h(p, t) = 0 (constraints/frame_point.py::FrameConstraint) with
// the ψ solver of constraints/psi.py::ManifoldSolver. The surface is a kind (plane, ...).
struct Constraint {
  std::string name;
  SurfaceKind kind = SurfaceKind::plane;
  int n = 0, m = 0;
  Idx q1, q2;
  int frame_id = 0;
  Vec3 local_point = Vec3::Zero();
  bool has_offset = false;
  double max_condition = 1e8, newton_tol = 1e-12;
  int newton_max_iter = 50;
  double curvature_bound = NaN;  // NaN: None
  // plane (constraints/plane.py::PlaneConstraint): G = nᵀ, h = n·p − (c + d(t))
  Vec3 normal = Vec3::UnitX();
  double offset = 0.0;
  bool moving = false;
  Signal motion;
  // line (constraints/line.py::LineConstraint): G = Nᵀ (2×3), h = Nᵀ (p − c_m(t)) − Nᵀ c
  Mat normals_t = Mat::Zero(2, 3);
  Vec line_offsets = Vec::Zero(2);
  // sphere (constraints/sphere.py::SphereConstraint): h = ‖p − c(t)‖ − r, G = n̂ᵀ
  Vec3 center = Vec3::Zero();
  double radius = 1.0;
  // point (constraints/point.py::PointConstraint): h = p − c − c_m(t), G = I
  Vec3 point = Vec3::Zero();
  // expression (constraints/expression.py::ExpressionConstraint): kind_expression.cpp
  std::shared_ptr<ExpressionKind> expression;
  std::shared_ptr<Kinematics> residual_kin;  // the robot.data that residual() computes into
  Constraint();
  ~Constraint();
  // the surface motion d(t), ḋ, d̈ at the last t asked (MotionSignal's per-instant memo)
  void motion_at(double t) const;
  mutable double motion_t = NaN;
  mutable Vec motion_d, motion_dd, motion_ddd;

  int single_q2() const { return m == 1 ? q2[0] : -1; }
  // kind-specific: (h, G, ∂h/∂t) at p (FrameConstraint._residual) and ∂²h/∂t² (_h_tt)
  void surface(const Vec3& p, double t, Vec& h, Mat& G, Vec& h_t) const;
  bool h_tt(double t, Vec& out) const;
  // SphereConstraint._rates: Ȧ = n̂ᵀ J̇_p + ṅᵀ J_p, drift = n̂ᵀ (a₀ − c̈) + ṅᵀ ė (G varies)
  void sphere_rates(const Vec3& p, const Mat& Jp, const Mat& Jdp, const Vec& dq, const Mat& G,
                    double t, Values& v) const;
  // FrameConstraint.evaluate (from a configured Kinematics) and .residual (its own data)
  Values evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t, bool need_rates) const;
  void evaluate(Kinematics& kin, const Vec& q, const Vec* dq, double t, bool need_rates,
                Values& v) const;  // the same into v (the hot path: no allocation)
  void residual(const Vec& q, double t, Vec& phi, Mat& A, Vec& phi_t) const;
  // psi.py::ManifoldSolver._newton; returns false in ``phi_valid`` when the step was certified
  struct Root {
    Vec q, phi, phi_t;
    Mat A;
    bool phi_valid = true;
  };
  void newton(const Vec& q0, double t, const Idx& idx, const char* what, const Vec& where,
              Values* first, Root& root) const;
  double certified_step_squared(bool square) const;
  // psi.py::ManifoldSolver.psi_from_state: (q_m, at_q, at_q_m)
  void psi_from_state(const Vec& q, double t, Vec& q_m, Values& at_q, Values& at_q_m) const;
  // state.py::velocity_map, velocity_map_rate, velocity_drift_rate
  // Constraint.evaluate / Constraint.state at (q, q̇, t) on a fresh Kinematics (for tests)
  Values evaluate_at(const Vec& q, const Vec* dq, double t) const;
  VelocityMap velocity_map(const Mat& A, const Vec& phi_t, const Vec& q) const;
  void velocity_map(const Mat& A, const Vec& phi_t, const Vec& q, VelocityMap& vm) const;
  Mat velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J) const;
  void velocity_map_rate(const Mat& inv, const Mat& A_dot, const Mat& J, Mat& Jd) const;
  Vec velocity_drift_rate(const Mat& inv, const Mat& A_dot, const Vec& v, const Vec& dq,
                          const Vec& drift) const;
  // Scratch buffers of the hot path, sized at the first call and reused (a Constraint is used
  // by one run at a time; the results the methods return never alias them).
  struct Work {
    Mat6x Jf, Jfd;                              // evaluate / residual: the frame Jacobians
    Mat G, Jp, Jdp;                             // evaluate: ∂h/∂p, J_p, J̇_p
    Eigen::Matrix<double, 3, Eigen::Dynamic> P3, P3d;  // evaluate: B J_f, B J̇_f (offset point)
    Vec htt;
    Mat Gr;                                     // residual: ∂h/∂p
    Vec q, phi, phi_t, trial, phi_trial, phi_t_trial, step, inv_phi;  // newton
    Mat A, A_trial, A2, inv;
    Root root;                                  // psi_from_state's
    Eigen::RowVectorXd row;                     // velocity_map_rate: Ȧ J
  };
  mutable Work w;
};

// x ↦ G x, element-wise when G is diagonal (control/operator.py::GainOperator).
struct Gain {
  Mat matrix;
  Vec diagonal;
  bool is_diagonal = false;
  void set(const Mat& G);
  Vec operator()(const Vec& x) const;
  void apply(const Vec& x, Vec& out) const;  // out = G x (out must not alias x)
};

// What the law computed at one (t, q, q̇, x_c) (control/controller.py::ControlOutput).
struct ControlOutput {
  double t = 0.0;
  Vec tau, e_m, s, q1d, dq1d, lam_d, e_f, theta_hat, v_a, rho;
  bool has_rho = false;
  // force extensions (control/force_extension.py): η (the integral's state, or the normal
  // estimator's feedforward −Y_n (θ̂_n − θ̂)), θ̂_n, and Y_n for the derivative
  Vec eta, theta_n;
  Mat Y_n;
  const char* eta_signal = nullptr;  // η's log name: force_integral, normal_feedforward, lam_int
};

// The paper's law (9)–(13), (5), (10)–(11) (control/law.py::RobustAdaptiveController) and
// its baselines no_robust / no_adaptation (control/baselines.py), paper_two_link regressor.
struct Law {
  std::shared_ptr<Constraint> constraint;  // the nominal constraint
  std::shared_ptr<Kinematics> kin;         // the controller's own pin.Data
  Law();
  ~Law();
  int n = 0, m = 0, n1 = 0, r = 0;
  bool use_robust = true, adapt = true;
  bool evaluate_at_measured = true, jacobian_at_measured = false;
  ProjectionKind projection = ProjectionKind::pomet_praly;
  Vec M, M2, inv_den;
  bool small = true;
  Gain Lm, K, Gamma, two_Pm, filter;
  double coefficient = 0.0, km = 0.0, kf = 0.0;
  double y2_fixed = NaN;  // NaN: on line (y2_norm = "online")
  double kappa = 0.8, g = 9.81;
  // the Coulomb columns' band ε (parameters.py::coulomb_columns): 0 = sign(q̇), > 0 sat(q̇/ε)
  double coulomb_band = 0.0;
  // regressor: "paper" (models/paper_two_link.py) or "standard" (parameters.py
  // StandardParameterization, with ``columns`` of BaseParameterization when not empty)
  RegressorKind regressor_kind = RegressorKind::paper;
  std::shared_ptr<Kinematics> reg, reg_2g;  // the model, and its copy with gravity 2g
  std::string friction = "joint";
  bool armature = false;
  int n_inertial = 0, n_standard = 0;
  Idx columns;
  Vec theta0;
  Signal q1d, lambda_d;
  // nominal_terms → (J, J̇, A, q_y, q̇_y) (MotionForceController.nominal_terms, _terms_at)
  void nominal_terms(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A) const;
  void terms_at(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J, Mat& Jd,
                Mat& A) const;
  Mat regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const;
  void regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du, Mat& Y) const;
  Mat standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const;
  void standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                          Mat& Y) const;
  void set_standard(const std::string& model_text, const std::string& friction, bool armature,
                    const Idx& columns);
  ControlOutput compute(double t, const Vec& q, const Vec& dq, const Vec& x) const;
  void compute(double t, const Vec& q, const Vec& dq, const Vec& x, ControlOutput& out) const;
  Vec derivative(const ControlOutput& out, const Vec& lam) const;
  void derivative(const ControlOutput& out, const Vec& lam, Vec& dx) const;
  Vec project(const Vec& theta_hat, const Vec& rho) const;  // control/projection.py::Projection
  // --- evaluate_at = "nominal_manifold" and the force extensions ---------------------------
  // force_extension: "none", "integral", "composite", "normal_adaptive" (LawOptions)
  ForceExtension force_extension = ForceExtension::none;
  double ki_f = 0.0, kc = 0.0;  // ForceIntegral.ki_f; CompositeAdaptation / NormalAdaptation.kc
  Vec int_M2, int_inv_den;      // ForceIntegral.clamp: (11) with M = L, ε = L/10
  int state_size() const;       // RobustAdaptiveController.state_size
  // MotionForceController.nominal_terms with evaluate_at = "nominal_manifold": also (q_m, q̇_m)
  void nominal_terms_manifold(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A,
                              Vec& q_m, Vec& dq_m) const;
  Mat normal_regressor(const Mat& Y, const Mat& A) const;      // force_extension.py
  Vec composite_rate(const Mat& Y_n, const Vec& z) const;      // CompositeAdaptation.rate
  void extension_force(ControlOutput& out, const Vec& x, const Mat& Y, const Mat& A,
                       Vec& force) const;  // the extension's terms of compute
  Vec extension_derivative(const ControlOutput& out, const Vec& lam_tilde,
                           const Vec& de_f) const;  // the extension's terms of derivative
  // --- controller.kind = "computed_torque" (control/baselines.py::ComputedTorqueController):
  // the nominal robot's M*, h* (model "robot") or Y θ̂(0) (model "parameterization", the law's
  // regressor), the gains Kp, Kd, ki; x_c = z = ∫λ̃ dt
  bool computed_torque = false, ct_regressor = false;
  Gain Kp, Kd;
  double ki = 0.0;
  std::shared_ptr<Kinematics> robot;  // ComputedTorqueController.robot (its own pin.Data)
  ControlOutput compute_computed_torque(double t, const Vec& q, const Vec& dq,
                                        const Vec& x) const;
  // MotionForceController.nominal_terms / _terms_at with needs_v_dot (v̇* too)
  void nominal_terms_v_dot(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A,
                           Vec& vd, Vec& q_m, Vec& dq_m) const;
  void terms_at_v_dot(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J,
                      Mat& Jd, Mat& A, Vec& vd) const;
  void project(const Vec& theta_hat, const Vec& rho, Vec& out) const;
  // Scratch buffers of the hot path (see Constraint::Work): compute, nominal_terms, terms_at,
  // the regressors, derivative.
  struct Work {
    Mat J, Jd, A, Y, Ystd;
    Vec ddq1d, lam_d_dot, lam_d_ddot, q1, dq1, de_m, q_a, dq_a, u, du, force, motion, y_theta,
        Js, YtJs;
    Mat rows, Gy;
    Vec q_m, dq1_m, Jdq1, dq_m;  // nominal_terms
    Vec q_e, dq_e;               // compute: (q_m, q̇_m) of evaluate_at = "nominal_manifold"
    Values at_q, at_q_m, values;
    VelocityMap known, own;
    Vec w1, w2, zero;  // standard_regressor
    Vec lam_tilde, filtered, de_f, projected;  // derivative
    double ref_t = NaN;  // q1d(t), q̇1d, q̈1d, λd(t) at the last t (compute's memo)
    Vec ref_q1d, ref_dq1d, ref_lam_d;
  };
  mutable Work w;
};

// q̈, λ, φ at one (t, q, q̇, τ) (simulation/plant.py::PlantSolution).
struct PlantSolution {
  Vec ddq, lam, phi;
};

// The true plant (simulation/plant.py::TruePlant) with joint friction
// (friction.py::JointFriction, sign model), surface friction (friction.py::TangentialFriction
// with a constant normal) and a signal disturbance (disturbance.py::SignalDisturbance).
struct Plant {
  std::shared_ptr<Constraint> constraint;  // the true constraint
  std::shared_ptr<Kinematics> kin;         // TruePlant.kinematics
  std::shared_ptr<Kinematics> dyn;         // TruePlant._data (M, C q̇ + g)
  Plant();
  ~Plant();
  int n = 0, m = 0;
  double two_alpha = 40.0, beta_sq = 400.0;
  double u_mass = 0.0, u_coriolis = 0.0, u_gravity = 0.0;
  double projection_tol = 1e-12;
  int projection_iterations = 5;
  bool has_friction = false, has_stribeck = false;
  Vec viscous, coulomb, stribeck, neg_inv_vs;
  bool stick_slip = false;  // friction.model = "stick_slip" (stiction.py)
  double stick_velocity = 0.01, stick_alpha = 20.0;
  Vec breakaway;
  Idx sticking(const Vec& dq) const;  // JointFriction.sticking
  bool has_tangential = false, tangential_normal_dir = false;
  bool tangential_constant_normal = true;  // false: N = A J_p⁺ per call (cartesian_normals)
  int tangential_frame = 0;
  Vec3 tangential_point = Vec3::Zero(), tangential_n = Vec3::UnitX();
  bool tangential_offset = false;
  double t_coulomb = 0.0, t_viscous = 0.0;
  double t_coulomb_band = 0.0;  // ε: ϑ3 w / max(‖w‖, ε) (TangentialFriction.coulomb_band)
  bool has_disturbance = false;
  Signal disturbance;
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
  // Scratch buffers of the hot path (see Constraint::Work)
  struct Work {
    Values values, pv;
    Vec extra, b0, rhs_b, a, b, x_a, ft, d, d1, d2, pa, Adq, phi_dot, gamma, r;
    Mat M, XA, S, At;
    Eigen::Matrix<double, 3, Eigen::Dynamic> P3;  // tangential_torque: J_p of an offset point
    Eigen::LLT<Mat, Eigen::Upper> llt;
    Mat6x Jf;
    Mat Jp;
    std::vector<char> stuck;
    double d_t = NaN;  // the disturbance at the last t (external_forces' memo)
  };
  mutable Work w;
};

// Loop settings (simulation/closed_loop.py::SimulationOptions).
struct Options {
  double step = 1e-3, t0 = 0.0, max_residual = 0.1, max_torque = 1e4;
  long n_steps = 0;
  int per_sample = 0, log_every = 1;
  Integrator integrator = Integrator::rk4;
  bool project_every_step = true;
};

// The closed loop and its integration (closed_loop.py::ClosedLoop and closed_loop.run), run in
// chunks so that Python can report progress and take Ctrl-C between them.
struct Run {
  std::shared_ptr<Law> law;
  std::shared_ptr<Plant> plant;
  Options opt;
  int n = 0, m = 0, nc = 0;
  Vec X;
  long k = 0;
  double t = 0.0;
  bool done = false;
  ControlOutput held;
  // status after advance(): "" running or finished, "diverged" (a _problem) or an error kind
  std::string status, message;
  std::vector<double> rows;  // the log, row after row (see row_layout)
  long n_rows = 0;
  struct Eval {
    ControlOutput out;  // the law's output at this evaluation (rhs without the hold)
    const ControlOutput* held = nullptr;  // under the zero-order hold: the held output
    const ControlOutput& output() const { return held != nullptr ? *held : out; }
    Vec lam, lam_meas, phi;
  };
  // Measurement noise (ClosedLoop.draw_noise, noise.py::MeasurementNoise.sample): the draws
  // Python made with the run's own generator, one row [n_q, n_q̇, n_λ] per draw, taken in the
  // order closed_loop.run draws them (one per control sample, or one per step); the current
  // draw is held until the next one
  bool has_noise = false;
  Mat noise_draws;
  long noise_next = 0;
  void draw_noise();
  // The force sensor's low-pass (noise.py::ForceLowPass): λ_s after x_c in X (nl = m entries),
  // λ̇_s = ω_c (λ − λ_s); nl = 0 without it
  int nl = 0;
  double lowpass_omega = 0.0;
  // ClosedLoop._control: the law at the measured (q + n_q, q̇ + n_q̇)
  void control(double t, const Vec& q, const Vec& dq, const Vec& xc, ControlOutput& out);
  void rhs(double t, const Vec& X, bool is_held, Eval& ev, Vec& dX);  // ClosedLoop.rhs
  void sample(double t, Vec& X, double period);                      // ClosedLoop.sample
  void append_row(double t, const Vec& X, const Eval& ev);  // ClosedLoop.row
  std::string problem(const Vec& first, const Eval& ev) const;  // closed_loop._problem
  void step(double t, const Vec& X, double h, const Vec& first, bool is_held,
            Vec& out);  // integrator.py
  // Scratch buffers of the loop (see Constraint::Work)
  struct Work {
    Eval ev, ev_step, ev_sample;
    Vec q, dq, xc, dxc, first, next, k2, k3, k4, Xs, dXs, pq, pdq;
    PlantSolution sol;
    Vec q1d, dq1d, lam_d, q1, e_m, s1, s2;  // append_row
    Vec nz_q, nz_dq, nz_lam, q_meas, dq_meas;  // the held noise draw, the measured (q, q̇)
  };
  Work w;
  long advance(long max_steps);  // closed_loop.run's loop, at most max_steps steps
  int row_size() const;
};

}  // namespace hfcore
