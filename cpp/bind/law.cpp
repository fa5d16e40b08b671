// The law part's binding: its parameter structs (controller, gains, options, regressors) and
// Law(constraint, model, controller, gains, options, regressor, q1d, λd, robot).
#include <pybind11/numpy.h>

#include "../law.hpp"
#include "fields.hpp"

namespace hfcore::bind {

namespace {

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

// A one-dimensional float array into ``out`` (its buffer reused when the size is the same);
// another shape is a ValueError naming the argument.
void read_vector(const Array& a, const char* name, Vec& out) {
  if (a.ndim() != 1)
    throw std::invalid_argument(std::string(name) + " must be a vector (a 1-D array), not " +
                                std::to_string(a.ndim()) + "-D");
  out = Eigen::Map<const Vec>(a.data(), a.shape(0));
}

}  // namespace

void bind_law(py::module_& mod) {
  mod.attr("INTEGRAL_EPSILON") = INTEGRAL_EPSILON;
  def_fields<ControllerParams>(mod, "ControllerParams", "[controller]: the law and its model");
  def_fields<LawGains>(mod, "LawGains", "[controller.gains], resolved");
  def_fields<LawOptions>(mod, "LawOptions", "[controller.options]");
  def_fields<PaperRegressorParams>(mod, "PaperRegressorParams", "the paper's regressor");
  def_fields<StandardRegressorParams>(mod, "StandardRegressorParams", "Pinocchio's regressor");

  // the law's regressor: PaperRegressorParams, or StandardRegressorParams with the model it
  // was built on
  py::class_<Regressor, std::shared_ptr<Regressor>>(mod, "Regressor")
      .def(py::init([](const py::object& params, const std::optional<std::string>& model_text) {
             if (py::isinstance<PaperRegressorParams>(params))
               return std::make_shared<Regressor>(params.cast<PaperRegressorParams>());
             if (!model_text) throw std::invalid_argument("a standard regressor needs its model");
             return std::make_shared<Regressor>(params.cast<StandardRegressorParams>(),
                                                make_kinematics(*model_text));
           }),
           py::arg("params"), py::arg("model_text"))
      .def_property_readonly("params",
                             [](const Regressor& r) -> py::object {
                               return r.standard ? py::cast(r.pin) : py::cast(r.paper);
                             })
      .def("__call__", [](const Regressor& r, const Vec& q, const Vec& dq, const Vec& u,
                          const Vec& du) {
        Mat Y;
        r(q, dq, u, du, Y);
        return Y;
      })
      // whether the recursion takes the model (a standard regressor of revolute and prismatic
      // joints), and its products (Y θ, Yᵀ W): the kernel agreement tests' probe
      .def_property_readonly("recursive", [](const Regressor& r) { return r.recursion != nullptr; })
      .def("products", [](const Regressor& r, const Vec& q, const Vec& dq, const Vec& u,
                          const Vec& du, const Vec& theta, const Mat& W) {
        if (r.recursion == nullptr)
          throw std::invalid_argument("this regressor has no recursive products");
        Vec y;
        Mat YtW;
        r.products(q, dq, u, du, theta, W, y, YtW);
        return py::make_tuple(y, YtW);
      });

  py::class_<Law, std::shared_ptr<Law>>(mod, "Law")
      .def(py::init([](std::shared_ptr<Constraint> c, const std::string& model_text,
                       const ControllerParams& controller, const LawGains& gains,
                       const LawOptions& options, std::shared_ptr<Regressor> regressor,
                       const Signal& q1d, const Signal& lambda_d,
                       const std::optional<std::string>& robot_text) {
             return std::make_shared<Law>(c, make_kinematics(model_text), controller, gains,
                                          options, regressor, q1d, lambda_d,
                                          robot_text ? make_kinematics(*robot_text) : nullptr);
           }),
           py::arg("constraint"), py::arg("model_text"), py::arg("controller"), py::arg("gains"),
           py::arg("options"), py::arg("regressor"), py::arg("q1d"), py::arg("lambda_d"),
           py::arg("robot_model"))
      .def_property_readonly("regressor_params",
                             [](const Law& law) -> py::object {
                               if (law.reg == nullptr) return py::none();
                               return law.reg->standard ? py::cast(law.reg->pin)
                                                        : py::cast(law.reg->paper);
                             })
      .def_property_readonly("state_size", &Law::state_size)
      .def_readonly("share_placements", &Law::share_placements)
      .def_property_readonly("gains", [](const Law& law) { return law.gains; })
      .def_property_readonly("options", [](const Law& law) { return law.options; })
      .def("regressor",
           [](const Law& law, const Vec& q, const Vec& dq, const Vec& u, const Vec& du) {
             return law.regressor(q, dq, u, du);
           })
      .def("compute",
           [](const Law& law, double t, const Vec& q, const Vec& dq, const Vec& x) {
             return output_dict(law.compute(t, q, dq, x));
           })
      .def("derivative",
           [](const Law& law, double t, const Array& q_in, const Array& dq_in, const Array& x_in,
              const Array& lam_in) {
             // the hot path's arguments and out-parameters, reused (benchmarks/bench_backends.py
             // times this call): a float64 vector is read in place, copied into its buffer
             thread_local ControlOutput out;
             thread_local Vec q, dq, x, lam, dx;
             read_vector(q_in, "q", q), read_vector(dq_in, "dq", dq);
             read_vector(x_in, "x", x), read_vector(lam_in, "lam", lam);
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
      .def("step",
           [](const Law& law, double t, const Vec& q, const Vec& dq, const Vec& x,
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
}

}  // namespace hfcore::bind
