// The law part: the paper's law (9)–(13), (5), (10)–(11) (control/law.py::
// RobustAdaptiveController), its baselines (control/baselines.py), the force extensions
// (control/force_extension.py) and the regressors (law.cpp, law_extensions.cpp).
#pragma once

#include "constraint.hpp"
#include "regressor_products.hpp"

namespace hfcore {

enum class ControllerKind { paper, no_robust, no_adaptation, computed_torque };
HFCORE_ENUM_NAMES(ControllerKind, "controller kind", "paper", "no_robust", "no_adaptation",
                  "computed_torque");
enum class CtModel { robot, parameterization };  // baselines.py::CT_MODELS
HFCORE_ENUM_NAMES(CtModel, "computed-torque model", "robot", "parameterization");
enum class EvaluationPoint { measured, nominal_manifold };  // options.py::EVALUATION_POINTS
HFCORE_ENUM_NAMES(EvaluationPoint, "evaluation point", "measured", "nominal_manifold");
enum class ProjectionKind { pomet_praly, simplified, none };  // projection.py::PROJECTIONS
HFCORE_ENUM_NAMES(ProjectionKind, "projection", "pomet_praly", "simplified", "none");
enum class FiveReading { rho4, delta };  // gains.py::FIVE_READINGS (resolved into δ)
HFCORE_ENUM_NAMES(FiveReading, "reading of the printed five", "rho4", "delta");
enum class Theta0Choice { nominal, zero };  // options.py::THETA0_CHOICES (resolved into θ̂(0))
HFCORE_ENUM_NAMES(Theta0Choice, "theta0 choice", "nominal", "zero");
enum class Y2Norm { online, bound };  // options.py::Y2_NORMS
HFCORE_ENUM_NAMES(Y2Norm, "y2_norm", "online", "bound");
// options.py::REGRESSOR_FORMS; auto_ is the recursion here (the compiled core's faster form)
enum class RegressorForm { auto_, recursive, explicit_ };
HFCORE_ENUM_NAMES(RegressorForm, "regressor form", "auto", "recursive", "explicit");
enum class ForceExtension { none, integral, composite, normal_adaptive };  // FORCE_EXTENSIONS
HFCORE_ENUM_NAMES(ForceExtension, "force extension", "none", "integral", "composite",
                  "normal_adaptive");
enum class RegressorFriction { joint, shared, none };  // parameters.py::FRICTION_MODELS
HFCORE_ENUM_NAMES(RegressorFriction, "regressor friction", "joint", "shared", "none");

//: force_extension.py::INTEGRAL_EPSILON (the integral's anti-windup ε = INTEGRAL_EPSILON · L)
constexpr double INTEGRAL_EPSILON = 0.1;

// [controller]: the law (kind) and the computed-torque baseline's model.
struct ControllerParams {
  ControllerKind kind;
  CtModel model;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, kind), HFCORE_FIELD(a, model);
  }
};

// [controller.gains], resolved (gains.py::Gains.resolve and the law's defaults: matrices of
// their sizes, optional numbers NaN, optional matrices empty). The design inputs k_bar, d3_bar,
// Q and rho4 are not read by the law (the five's reading is resolved into delta).
struct LawGains {
  Mat Lambda_m, K, Pm, Lambda_f, Gamma, Q, Kp, Kd;
  double kf, k_theta, km, gamma, rho4, delta, epsilon, k_bar, d3_bar, ki, ki_f, integral_limit,
      kc;
  Vec M, theta0;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, Lambda_m), HFCORE_FIELD(a, K), HFCORE_FIELD(a, Pm);
    HFCORE_FIELD(a, Lambda_f), HFCORE_FIELD(a, Gamma), HFCORE_FIELD(a, kf);
    HFCORE_FIELD(a, k_theta), HFCORE_FIELD(a, km), HFCORE_FIELD(a, gamma);
    HFCORE_FIELD(a, rho4), HFCORE_FIELD(a, delta), HFCORE_FIELD(a, epsilon);
    HFCORE_FIELD(a, M), HFCORE_FIELD(a, theta0), HFCORE_FIELD(a, k_bar);
    HFCORE_FIELD(a, d3_bar), HFCORE_FIELD(a, Q), HFCORE_FIELD(a, Kp), HFCORE_FIELD(a, Kd);
    HFCORE_FIELD(a, ki), HFCORE_FIELD(a, ki_f), HFCORE_FIELD(a, integral_limit);
    HFCORE_FIELD(a, kc);
  }
};

// [controller.options] (options.py::LawOptions); five_reading, theta0, bound_scale and
// bound_floor are resolved into the gains before the law is built (their values are still
// known by name: another one is refused like any other).
struct LawOptions {
  FiveReading five_reading;
  Theta0Choice theta0;
  EvaluationPoint evaluate_at, jacobian_at;
  ProjectionKind projection;
  double bound_scale, bound_floor, y2_bound;
  Y2Norm y2_norm;
  ForceExtension force_extension;
  RegressorForm regressor;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, five_reading), HFCORE_FIELD(a, evaluate_at);
    HFCORE_FIELD(a, jacobian_at), HFCORE_FIELD(a, projection), HFCORE_FIELD(a, theta0);
    HFCORE_FIELD(a, bound_scale), HFCORE_FIELD(a, bound_floor), HFCORE_FIELD(a, y2_norm);
    HFCORE_FIELD(a, y2_bound), HFCORE_FIELD(a, force_extension), HFCORE_FIELD(a, regressor);
  }
};

// The paper's regressor (models/paper_two_link.py::PaperTwoLinkParameterization).
struct PaperRegressorParams {
  double kappa, g, coulomb_band;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, kappa), HFCORE_FIELD(a, g), HFCORE_FIELD(a, coulomb_band);
  }
};

// Pinocchio's regressor (parameters.py::StandardParameterization; ``columns``: the base
// columns of a BaseParameterization, empty for the standard one).
struct StandardRegressorParams {
  RegressorFriction friction;
  bool armature;
  double coulomb_band;
  Idx columns;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, friction), HFCORE_FIELD(a, armature), HFCORE_FIELD(a, coulomb_band);
    HFCORE_FIELD(a, columns);
  }
};

// x ↦ G x, element-wise when G is diagonal (control/operator.py::GainOperator).
struct Gain {
  Mat matrix;
  Vec diagonal;
  bool is_diagonal = false;
  Gain() = default;
  explicit Gain(const Mat& G);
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

// The regressor Y(q, q̇, u, u̇) of the law's parameterisation: the paper's
// (models/paper_two_link.py::PaperTwoLinkParameterization.regressor_unchecked) or Pinocchio's
// (parameters.py::StandardParameterization / BaseParameterization.regressor_unchecked).
class Regressor {
 public:
  explicit Regressor(const PaperRegressorParams& params);
  Regressor(const StandardRegressorParams& params, std::shared_ptr<Kinematics> model);
  const bool standard;
  const PaperRegressorParams paper;
  const StandardRegressorParams pin;
  const std::shared_ptr<Kinematics> reg, reg_2g;  // the model, and its copy with gravity 2g
  const int n_inertial, n_standard;               // the standard columns: inertial, all
  // the recursion of the standard regressor's products (null: the paper's regressor, or a
  // model with a joint the recursion does not take, RegressorProducts::unsupported)
  const std::shared_ptr<const RegressorProducts> recursion;
  void operator()(const Vec& q, const Vec& dq, const Vec& u, const Vec& du, Mat& Y) const;
  // Y θ (nv) and Yᵀ W (r × k) by the recursion, Y not formed
  // (regressor_product.py::RegressorProducts.__call__); needs ``recursion``
  // (``placed``: reg configured at q, its placements read: RegressorProducts::operator())
  void products(const Vec& q, const Vec& dq, const Vec& u, const Vec& du, const Vec& theta,
                const Mat& W, Vec& y, Mat& YtW, Kinematics* placed = nullptr) const;

 private:
  void standard_regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du,
                          Mat& Y) const;
  struct Work {
    Vec w1, w2, zero;
    Mat Ystd;
    Vec full;    // products: θ_b scattered into the standard columns
    Mat YtWstd;  // products: Yᵀ W of the standard columns
  };
  mutable Work w;
};

// MotionForceController.nominal_terms: ψ*'s Newton solve from the measured q, its failure a
// ControlError naming the measured q1 (law.cpp); at_q on ``at_q_kin`` when given
void psi_for_law(const Constraint& c, const Vec& q, double t, Vec& q_m, Values& at_q,
                 Values& at_q_m, Kinematics* at_q_kin = nullptr);

class Law {
 public:
  Law(std::shared_ptr<Constraint> constraint, std::shared_ptr<Kinematics> kin,
      const ControllerParams& controller, const LawGains& gains, const LawOptions& options,
      std::shared_ptr<const Regressor> regressor, const Signal& q1d, const Signal& lambda_d,
      std::shared_ptr<Kinematics> robot);
  // the parameters (const: the Model side) ...
  const std::shared_ptr<Constraint> constraint;  // the nominal constraint
  const std::shared_ptr<Kinematics> kin;         // the controller's own pin.Data
  const ControllerParams controller;
  const LawGains gains;
  const LawOptions options;
  const std::shared_ptr<const Regressor> reg;    // null: computed torque on the robot model
  const Signal q1d, lambda_d;
  const std::shared_ptr<Kinematics> robot;       // ComputedTorqueController.robot
  // ... and the constants derived from them once (law.py RobustAdaptiveController.__init__)
  const int n, m, n1, r;
  const bool use_robust, adapt, computed_torque, ct_regressor;
  const bool evaluate_at_measured, jacobian_at_measured;
  const ForceExtension force_extension;  // "composite" without adaptation: "none"
  const Gain Lm, K, Gamma, two_Pm, filter, Kp, Kd;
  const Vec M2, inv_den, int_M2, int_inv_den;
  const double coefficient, y2_fixed;  // ¼ kθ δ², ‖Y2‖² of y2_norm = "bound" (NaN: on line)
  // law.py::_regressor_products: options.regressor = "recursive" and a regressor that takes
  // it; the template of its W = [J* s, E2] (J* s when adapting, E2 when the rows E2ᵀ Y are
  // used: ‖Y2‖ on line, the normal regressor)
  const bool recursive;
  const Mat product_columns;
  // the recursion reads the placements of ψ*'s first evaluation (at the measured q, on the
  // regressor's model): recursive, Y at the measured q, J* at q_m, and the regressor's model
  // the constraint's (kinematics once per state)
  const bool share_placements;

  int state_size() const;  // RobustAdaptiveController.state_size
  ControlOutput compute(double t, const Vec& q, const Vec& dq, const Vec& x) const;
  void compute(double t, const Vec& q, const Vec& dq, const Vec& x, ControlOutput& out) const;
  Vec derivative(const ControlOutput& out, const Vec& lam) const;
  void derivative(const ControlOutput& out, const Vec& lam, Vec& dx) const;
  Mat regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du) const;
  void regressor(const Vec& q, const Vec& dq, const Vec& u, const Vec& du, Mat& Y) const;
  Vec project(const Vec& theta_hat, const Vec& rho) const;  // control/projection.py
  void project(const Vec& theta_hat, const Vec& rho, Vec& out) const;

 private:
  // nominal_terms → (J, J̇, A) (MotionForceController.nominal_terms, _terms_at); returns the
  // regressor's Kinematics left configured at the measured q when ψ*'s first evaluation ran
  // on it (the recursion then reads its placements), else null
  Kinematics* nominal_terms(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd,
                            Mat& A) const;
  void terms_at(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J, Mat& Jd,
                Mat& A) const;
  // --- law_extensions.cpp: evaluate_at = "nominal_manifold", the force extensions, and
  // controller.kind = "computed_torque" (control/baselines.py::ComputedTorqueController)
  void nominal_terms_manifold(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A,
                              Vec& q_m, Vec& dq_m) const;
  Mat normal_regressor(const Mat& rows, const Mat& A) const;  // of the rows E2ᵀ Y
  Vec composite_rate(const Mat& Y_n, const Vec& z) const;  // CompositeAdaptation.rate
  void extension_force(ControlOutput& out, const Vec& x, const Mat& rows, const Mat& A,
                       Vec& force) const;  // the extension's terms of compute
  Vec extension_derivative(const ControlOutput& out, const Vec& lam_tilde,
                           const Vec& de_f) const;  // the extension's terms of derivative
  ControlOutput compute_computed_torque(double t, const Vec& q, const Vec& dq,
                                        const Vec& x) const;
  void nominal_terms_v_dot(const Vec& q, const Vec& dq, double t, Mat& J, Mat& Jd, Mat& A,
                           Vec& vd, Vec& q_m, Vec& dq_m) const;
  void terms_at_v_dot(const Vec& q, const Vec& dq, double t, const VelocityMap* known, Mat& J,
                      Mat& Jd, Mat& A, Vec& vd) const;
  // Scratch buffers of the hot path (the Data side; see Constraint::Work)
  struct Work {
    Mat J, Jd, A, Y;
    Vec ddq1d, lam_d_dot, lam_d_ddot, q1, dq1, de_m, q_a, dq_a, u, du, force, motion, y_theta,
        Js, YtJs;
    Mat rows, Gy, W, YtW;  // rows: E2ᵀ Y (m × r); W, YtW: the recursion's columns, Yᵀ W
    Vec q_m, dq1_m, Jdq1, dq_m;  // nominal_terms
    Vec q_e, dq_e;               // compute: (q_m, q̇_m) of evaluate_at = "nominal_manifold"
    Values at_q, at_q_m, values;
    VelocityMap known, own;
    Vec lam_tilde, filtered, de_f, projected;  // derivative
    double ref_t = NaN;  // q1d(t), q̇1d, q̈1d, λd(t) at the last t (compute's memo)
    Vec ref_q1d, ref_dq1d, ref_lam_d;
  };
  mutable Work w;
};

}  // namespace hfcore
