// holoforce._core: the Python module of the compiled core (pybind11). The objects are built by
// holoforce/simulation/compiled.py from the Python ones; nothing here is a user-facing API.
#include <cstdint>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "core.hpp"  // no Pinocchio header here: pybind11 and Eigen only (compile time)
#include "kind_expression.hpp"

namespace py = pybind11;
using namespace hfcore;

namespace {

py::dict values_dict(const Values& v) {
  py::dict d;
  d["phi"] = v.phi;
  d["A"] = v.A;
  d["phi_t"] = v.phi_t;
  if (v.rates) {
    d["A_dot"] = v.A_dot;
    d["drift"] = v.drift;
  }
  return d;
}

py::dict output_dict(const ControlOutput& o) {
  py::dict d;
  d["t"] = o.t;
  d["tau"] = o.tau;
  d["e_m"] = o.e_m;
  d["s"] = o.s;
  d["q1d"] = o.q1d;
  d["dq1d"] = o.dq1d;
  d["lam_d"] = o.lam_d;
  d["e_f"] = o.e_f;
  d["theta_hat"] = o.theta_hat;
  d["v_a"] = o.v_a;
  if (o.has_rho) d["rho"] = o.rho;
  // the force extensions' signals (law.py RobustAdaptiveController.compute)
  // and the computed-torque law's lam_int (baselines.py ComputedTorqueController.compute)
  if (o.eta_signal != nullptr) d[o.eta_signal] = o.eta;
  if (o.theta_n.size()) d["theta_hat_normal"] = o.theta_n;
  if (o.Y_n.size()) d["Y_n"] = o.Y_n;
  return d;
}

// A float array (converted like np.asarray(·, dtype=float)) and its copy as a vector of ``size``
// entries when it is one-dimensional of that size (robot/validation.py::as_vector's shape test).
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
bool as_vector(const Array& a, long size, Vec& out) {
  if (a.ndim() != 1 || a.shape(0) != size) return false;
  out = Eigen::Map<const Vec>(a.data(), size);
  return true;
}

}  // namespace

PYBIND11_MODULE(_core, mod) {
  mod.doc() = "holoforce's compiled core (rfc/0008-performance.md); Python is the reference";
  mod.attr("PINOCCHIO_VERSION") = pinocchio_version();  // the headers it was compiled against

  static py::exception<CoreError> core_error(mod, "CoreError");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const CoreError& e) {
      PyErr_SetObject(core_error.ptr(), py::make_tuple(e.kind, e.what()).ptr());
    }
  });

  // M (symmetric), g, C q̇ + g, a frame's placement, Jacobian and its rate: the kinematics and
  // dynamics agreement test's probe
  mod.def("probe", [](const std::string& text, const Vec& q, const Vec& dq, int fid) {
    const Probe p = probe(text, q, dq, fid);
    py::dict d;
    d["M"] = p.M, d["g"] = p.g, d["nle"] = p.nle, d["translation"] = p.translation;
    d["rotation"] = p.rotation, d["J"] = p.J, d["J_dot"] = p.J_dot, d["nq"] = p.nq;
    return d;
  });

  py::class_<Signal>(mod, "Signal")
      .def(py::init<int>())
      .def("add_constant",
           [](Signal& s, const Vec& c) { s.terms.push_back({false, c, Vec(), Vec(), Vec()}); })
      .def("add_sinusoid",
           [](Signal& s, const Vec& o, const Vec& a, const Vec& w, const Vec& p) {
             s.terms.push_back({true, o, a, w, p});
           })
      .def("add_polynomial",  // Polynomial: the coefficient rows of x, ẋ, ẍ (lowest first)
           [](Signal& s, const Mat& c, const Mat& d1, const Mat& d2) {
             Signal::Term term;
             term.kind = Signal::Term::POLYNOMIAL;
             term.coefficients = {c, d1, d2};
             s.terms.push_back(term);
           })
      .def("add_spline",  // Spline: scipy PPoly breaks and per-interval (order × size) blocks
           [](Signal& s, const std::vector<double>& breaks, const std::vector<Mat>& blocks) {
             Signal::Term term;
             term.kind = Signal::Term::SPLINE;
             term.breaks = breaks, term.coefficients = blocks;
             s.terms.push_back(term);
           })
      .def("add_cubic",  // CubicPieces: Horner on [start, end], a TrajectoryError outside
           [](Signal& s, const std::vector<double>& breaks, const std::vector<Mat>& blocks,
              double start, double end, const std::string& subject) {
             Signal::Term term;
             term.kind = Signal::Term::CUBIC;
             term.breaks = breaks, term.coefficients = blocks;
             term.start = start, term.end = end, term.subject = subject;
             s.terms.push_back(term);
           })
      .def("__call__", [](const Signal& s, double t) {
        Vec x, dx, ddx;
        s.value(t, x, dx, ddx);
        return py::make_tuple(x, dx, ddx);
      });

  py::class_<Constraint, std::shared_ptr<Constraint>>(mod, "Constraint")
      .def(py::init([](const std::string& model_text) {
        auto c = std::make_shared<Constraint>();
        c->residual_kin = make_kinematics(model_text);
        c->n = kinematics_nv(*c->residual_kin);
        return c;
      }))
      .def_readwrite("name", &Constraint::name)
      .def_property(
          "kind", [](const Constraint& c) { return to_name(SURFACE_KINDS, c.kind); },
          [](Constraint& c, const std::string& name) {
            c.kind = from_name<SurfaceKind>(SURFACE_KINDS, "constraint kind", name);
          })
      .def_readwrite("m", &Constraint::m)
      .def_readwrite("q1", &Constraint::q1)
      .def_readwrite("q2", &Constraint::q2)
      .def_readwrite("frame_id", &Constraint::frame_id)
      .def_readwrite("local_point", &Constraint::local_point)
      .def_readwrite("has_offset", &Constraint::has_offset)
      .def_readwrite("max_condition", &Constraint::max_condition)
      .def_readwrite("newton_tol", &Constraint::newton_tol)
      .def_readwrite("newton_max_iter", &Constraint::newton_max_iter)
      .def_readwrite("curvature_bound", &Constraint::curvature_bound)
      .def_readwrite("normal", &Constraint::normal)
      .def_readwrite("offset", &Constraint::offset)
      .def_readwrite("moving", &Constraint::moving)
      .def_property(
          "motion", [](const Constraint& c) { return c.motion; },
          [](Constraint& c, const Signal& s) {
            c.motion = s;
            c.motion_t = NaN;  // the memo of the previous motion
          })
      .def_readwrite("normals_t", &Constraint::normals_t)
      .def_readwrite("line_offsets", &Constraint::line_offsets)
      .def_readwrite("center", &Constraint::center)
      .def_readwrite("radius", &Constraint::radius)
      .def_readwrite("point", &Constraint::point)
      .def(
          "set_expression",  // constraints/compiled.py: the generated functions' C addresses
          [](Constraint& c, std::uintptr_t values, std::uintptr_t rates, int size,
             const Idx& frame_ids, bool uses_q, const Vec& theta) {
            auto e = std::make_shared<ExpressionKind>();
            e->values = reinterpret_cast<ExpressionValuesFn>(values);
            e->rates = reinterpret_cast<ExpressionRatesFn>(rates);
            e->m = c.m, e->size = size, e->n = c.n;
            e->frame_ids = frame_ids, e->uses_q = uses_q, e->theta = theta;
            c.expression = e;
          })
      .def("residual",
           [](const Constraint& c, const Vec& q, double t) {
             Vec phi, phi_t;
             Mat A;
             c.residual(q, t, phi, A, phi_t);
             return py::make_tuple(phi, A, phi_t);
           })
      .def("evaluate",
           [](const Constraint& c, const Vec& q, std::optional<Vec> dq, double t) {
             return values_dict(c.evaluate_at(q, dq ? &*dq : nullptr, t));
           })
      .def("psi_from_state",
           [](const Constraint& c, const Vec& q, double t) {
             Vec q_m;
             Values at_q, at_q_m;
             c.psi_from_state(q, t, q_m, at_q, at_q_m);
             return py::make_tuple(q_m, values_dict(at_q), values_dict(at_q_m));
           })
      .def("state",
           [](const Constraint& c, const Vec& q, const Vec& dq, double t) {
             // ConstrainedState's J, v, J̇, v̇ at (q, q̇, t)
             const Values v = c.evaluate_at(q, &dq, t);
             const VelocityMap vm = c.velocity_map(v.A, v.phi_t, q);
             py::dict d = values_dict(v);
             d["J"] = vm.J;
             d["v"] = vm.v;
             d["J_dot"] = c.velocity_map_rate(vm.inv, v.A_dot, vm.J);
             d["v_dot"] = c.velocity_drift_rate(vm.inv, v.A_dot, vm.v, dq, v.drift);
             d["cond"] = vm.cond;
             return d;
           });

  py::class_<Law, std::shared_ptr<Law>>(mod, "Law")
      .def(py::init([](std::shared_ptr<Constraint> c, const std::string& model_text) {
        auto law = std::make_shared<Law>();
        law->constraint = c;
        law->kin = make_kinematics(model_text);
        return law;
      }))
      .def_readwrite("n", &Law::n)
      .def_readwrite("m", &Law::m)
      .def_readwrite("n1", &Law::n1)
      .def_readwrite("r", &Law::r)
      .def_readwrite("use_robust", &Law::use_robust)
      .def_readwrite("adapt", &Law::adapt)
      .def_readwrite("jacobian_at_measured", &Law::jacobian_at_measured)
      .def_readwrite("evaluate_at_measured", &Law::evaluate_at_measured)
      .def_property(
          "force_extension",
          [](const Law& law) { return to_name(FORCE_EXTENSIONS, law.force_extension); },
          [](Law& law, const std::string& name) {
            law.force_extension =
                from_name<ForceExtension>(FORCE_EXTENSIONS, "force extension", name);
          })
      .def_readwrite("ki_f", &Law::ki_f)
      .def_readwrite("kc", &Law::kc)
      .def_readwrite("int_M2", &Law::int_M2)
      .def_readwrite("int_inv_den", &Law::int_inv_den)
      .def_property_readonly("state_size", &Law::state_size)
      .def_readwrite("computed_torque", &Law::computed_torque)
      .def_readwrite("ct_regressor", &Law::ct_regressor)
      .def_readwrite("ki", &Law::ki)
      .def_readwrite("theta0", &Law::theta0)
      .def("set_robot",
           [](Law& law, const std::string& model_text) { law.robot = make_kinematics(model_text); })
      .def_property(
          "projection", [](const Law& law) { return to_name(PROJECTION_KINDS, law.projection); },
          [](Law& law, const std::string& name) {
            law.projection = from_name<ProjectionKind>(PROJECTION_KINDS, "projection", name);
          })
      .def_readwrite("M", &Law::M)
      .def_readwrite("M2", &Law::M2)
      .def_readwrite("inv_den", &Law::inv_den)
      .def_readwrite("coefficient", &Law::coefficient)
      .def_readwrite("km", &Law::km)
      .def_readwrite("kf", &Law::kf)
      .def_readwrite("y2_fixed", &Law::y2_fixed)
      .def_readwrite("kappa", &Law::kappa)
      .def_readwrite("coulomb_band", &Law::coulomb_band)
      .def_readwrite("g", &Law::g)
      .def_property(
          "q1d", [](const Law& law) { return law.q1d; },
          [](Law& law, const Signal& s) {
            law.q1d = s;
            law.w.ref_t = NaN;  // the memo of the previous references
          })
      .def_property(
          "lambda_d", [](const Law& law) { return law.lambda_d; },
          [](Law& law, const Signal& s) {
            law.lambda_d = s;
            law.w.ref_t = NaN;
          })
      .def("set_standard", &Law::set_standard)
      .def("set_gain",
           [](Law& law, const std::string& which, const Mat& G) {
             Gain* gain = which == "Lambda_m" ? &law.Lm
                          : which == "K"      ? &law.K
                          : which == "Gamma"  ? &law.Gamma
                          : which == "two_Pm" ? &law.two_Pm
                          : which == "filter" ? &law.filter
                          : which == "Kp"     ? &law.Kp
                          : which == "Kd"     ? &law.Kd
                                              : nullptr;
             if (gain == nullptr) throw std::invalid_argument("unknown gain " + which);
             gain->set(G);
           })
      .def("regressor",
           [](const Law& law, const Vec& q, const Vec& dq, const Vec& u, const Vec& du) {
             return law.regressor(q, dq, u, du);
           })
      .def("compute",
           [](const Law& law, double t, const Vec& q, const Vec& dq, const Vec& x) {
             return output_dict(law.compute(t, q, dq, x));
           })
      .def("derivative",
           [](const Law& law, double t, const Vec& q, const Vec& dq, const Vec& x, const Vec& lam) {
             // the hot path's out-parameters (benchmarks/bench_backends.py times this call)
             thread_local ControlOutput out;
             thread_local Vec dx;
             law.compute(t, q, dq, x, out);
             law.derivative(out, lam, dx);
             return dx;
           })
      // control/compiled.py::CompiledController: the evaluation kept as an Output, ẋ_c of it,
      // and Controller.step in one call: τ, then x_c + dt ẋ_c (forward Euler)
      .def("evaluate",
           [](const Law& law, double t, const Vec& q, const Vec& dq, const Vec& x) {
             return law.compute(t, q, dq, x);
           })
      .def("rate",
           [](const Law& law, const ControlOutput& out, const Vec& lam) {
             return law.derivative(out, lam);
           })
      .def("step", [](const Law& law, double t, const Vec& q, const Vec& dq, const Vec& x,
                      const Vec& lam, double dt) {
        ControlOutput out;
        law.compute(t, q, dq, x, out);
        Vec dx;
        law.derivative(out, lam, dx);
        Vec x_next = x + dt * dx;  // Controller.step: self._x + dt * self.derivative(out, λ)
        Vec tau = out.tau;
        return py::make_tuple(tau, x_next, std::move(out));
      })
      // the same, after the checks of MotionForceController._check_q / _check_lam / _check_x
      // (sizes; q, q̇, λ finite): None when one fails, and Python's checks then raise
      .def("step_checked", [](const Law& law, double t, const Array& q_in, const Array& dq_in,
                              const Array& x_in, const Array& lam_in, double dt) -> py::object {
        Vec q, dq, x, lam;  // np.asarray(·, dtype=float) of shape (size,), else None
        if (!as_vector(q_in, law.n, q) || !as_vector(dq_in, law.n, dq) ||
            !as_vector(lam_in, law.m, lam) || !as_vector(x_in, law.state_size(), x) ||
            !q.allFinite() || !dq.allFinite() || !lam.allFinite())
          return py::none();
        ControlOutput out = law.compute(t, q, dq, x);
        const Vec dx = law.derivative(out, lam);
        Vec x_next = x + dt * dx;  // Controller.step: self._x + dt * self.derivative(out, λ)
        Vec tau = out.tau;
        return py::make_tuple(tau, x_next, std::move(out));
      });

  py::class_<ControlOutput>(mod, "Output")  // one evaluation of Law.compute
      .def_readonly("t", &ControlOutput::t)
      .def_readonly("tau", &ControlOutput::tau)
      .def("signals", &output_dict);

  py::class_<Plant, std::shared_ptr<Plant>>(mod, "Plant")
      .def(py::init([](std::shared_ptr<Constraint> c, const std::string& model_text) {
        auto p = std::make_shared<Plant>();
        p->constraint = c;
        p->kin = make_kinematics(model_text);
        p->dyn = copy_kinematics(*p->kin);
        p->n = kinematics_nv(*p->kin);
        p->m = c->m;
        return p;
      }))
      .def_readwrite("two_alpha", &Plant::two_alpha)
      .def_readwrite("beta_sq", &Plant::beta_sq)
      .def_readwrite("u_mass", &Plant::u_mass)
      .def_readwrite("u_coriolis", &Plant::u_coriolis)
      .def_readwrite("u_gravity", &Plant::u_gravity)
      .def_readwrite("projection_tol", &Plant::projection_tol)
      .def_readwrite("projection_iterations", &Plant::projection_iterations)
      .def_readwrite("has_friction", &Plant::has_friction)
      .def_readwrite("has_stribeck", &Plant::has_stribeck)
      .def_readwrite("viscous", &Plant::viscous)
      .def_readwrite("coulomb", &Plant::coulomb)
      .def_readwrite("stribeck", &Plant::stribeck)
      .def_readwrite("neg_inv_vs", &Plant::neg_inv_vs)
      .def_readwrite("stick_slip", &Plant::stick_slip)
      .def_readwrite("stick_velocity", &Plant::stick_velocity)
      .def_readwrite("stick_alpha", &Plant::stick_alpha)
      .def_readwrite("breakaway", &Plant::breakaway)
      .def_readwrite("has_tangential", &Plant::has_tangential)
      .def_readwrite("tangential_normal_dir", &Plant::tangential_normal_dir)
      .def_readwrite("tangential_frame", &Plant::tangential_frame)
      .def_readwrite("tangential_constant_normal", &Plant::tangential_constant_normal)
      .def_readwrite("tangential_point", &Plant::tangential_point)
      .def_readwrite("tangential_offset", &Plant::tangential_offset)
      .def_readwrite("tangential_n", &Plant::tangential_n)
      .def_readwrite("t_coulomb", &Plant::t_coulomb)
      .def_readwrite("t_viscous", &Plant::t_viscous)
      .def_readwrite("t_coulomb_band", &Plant::t_coulomb_band)
      .def_readwrite("has_disturbance", &Plant::has_disturbance)
      .def_property(
          "disturbance", [](const Plant& p) { return p.disturbance; },
          [](Plant& p, const Signal& s) {
            p.disturbance = s;
            p.w.d_t = NaN;  // the memo of the previous disturbance
          })
      .def("solve",
           [](Plant& p, double t, const Vec& q, const Vec& dq, const Vec& tau) {
             thread_local PlantSolution s;
             p.solve(t, q, dq, tau, s);
             return py::make_tuple(s.ddq, s.lam, s.phi);
           })
      .def("external_forces", &Plant::external_forces_at)
      .def("project", [](Plant& p, Vec q, Vec dq, double t) {
        p.project(q, dq, t);
        return py::make_tuple(q, dq);
      });

  py::class_<Run>(mod, "Run")
      .def(py::init([](std::shared_ptr<Law> law, std::shared_ptr<Plant> plant, const Vec& X0) {
        auto run = std::make_unique<Run>();
        run->law = law;
        run->plant = plant;
        run->n = plant->n;
        run->m = plant->m;
        run->nc = law->state_size();
        run->X = X0;
        return run;
      }))
      .def("configure",
           [](Run& run, double step, double t0, long n_steps, int per_sample, int log_every,
              const std::string& integrator, double max_residual, double max_torque,
              bool project_every_step) {
             run.opt.step = step, run.opt.t0 = t0, run.opt.n_steps = n_steps;
             run.opt.per_sample = per_sample, run.opt.log_every = log_every;
             run.opt.integrator = from_name<Integrator>(INTEGRATORS, "integrator", integrator);
             run.opt.max_residual = max_residual;
             run.opt.max_torque = max_torque, run.opt.project_every_step = project_every_step;
             run.rows.reserve(size_t(n_steps / log_every + 2) * run.row_size());
           })
      .def("measurement",
           [](Run& run, const Mat& noise_draws, double lowpass_omega) {
             // closed_loop.ClosedLoop's noise draws (0 rows: none) and force low-pass (0: none)
             run.has_noise = noise_draws.rows() > 0;
             run.noise_draws = noise_draws;
             run.noise_next = 0;
             run.nl = lowpass_omega > 0.0 ? run.m : 0;
             run.lowpass_omega = lowpass_omega;
           })
      .def("advance",
           [](Run& run, long max_steps) {
             py::gil_scoped_release release;
             return run.advance(max_steps);
           })
      .def_readonly("done", &Run::done)
      .def_readonly("status", &Run::status)
      .def_readonly("message", &Run::message)
      .def_readonly("k", &Run::k)
      .def_readonly("t", &Run::t)
      .def_readonly("n_rows", &Run::n_rows)
      .def("rows", [](const Run& run) {
        const int w = run.row_size();
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
            table(run.rows.data(), run.n_rows, w);
        return Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>(table);
      });
}
