// The constraint part's binding: ConstraintParams, one parameter class per surface kind, and
// Constraint(model, params, kind_params). A new kind: its file kinds/<kind>.hpp (a parameter
// struct with Serialize, a Surface) and one add_kind line below.
#include "../kinds/expression.hpp"
#include "../kinds/line.hpp"
#include "../kinds/plane.hpp"
#include "../kinds/point.hpp"
#include "../kinds/sphere.hpp"
#include "fields.hpp"

namespace hfcore::bind {

namespace {

using ConstraintClass = py::class_<Constraint, std::shared_ptr<Constraint>>;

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

// The kind ``name``: its parameter class (core.KINDS[name]) and the Constraint built on it.
template <class Params, class Kind>
void add_kind(py::module_& mod, ConstraintClass& cls, py::dict& kinds, const char* name,
              const char* class_name) {
  kinds[name] = def_fields<Params>(mod, class_name, "a surface kind's fields");
  cls.def(py::init([name](const std::string& model_text, const ConstraintParams& params,
                          const Params& kind) {
            auto c = std::make_shared<Constraint>(params, std::make_unique<Kind>(kind),
                                                  make_kinematics(model_text));
            c->kind = name;
            return c;
          }),
          py::arg("model_text"), py::arg("params"), py::arg("kind"));
}

}  // namespace

void bind_constraint(py::module_& mod) {
  def_fields<ConstraintParams>(mod, "ConstraintParams", "FrameConstraint's fields");
  ConstraintClass cls(mod, "Constraint");
  py::dict kinds;
  add_kind<PlaneParams, PlaneSurface>(mod, cls, kinds, "plane", "PlaneParams");
  add_kind<LineParams, LineSurface>(mod, cls, kinds, "line", "LineParams");
  add_kind<SphereParams, SphereSurface>(mod, cls, kinds, "sphere", "SphereParams");
  add_kind<PointParams, PointSurface>(mod, cls, kinds, "point", "PointParams");
  add_kind<ExpressionParams, ExpressionSurface>(mod, cls, kinds, "expression", "ExpressionParams");
  mod.attr("KINDS") = kinds;  // kind name → its parameter class
  cls.def_property_readonly("kind", [](const Constraint& c) { return c.kind; })
      .def_property_readonly("params", [](const Constraint& c) { return c.p; })
      .def_property_readonly("m", [](const Constraint& c) { return c.m; })
      .def_property_readonly("newton_evaluations",
                             [](const Constraint& c) { return c.newton_evaluations(); })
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
      .def("state", [](const Constraint& c, const Vec& q, const Vec& dq, double t) {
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
}

}  // namespace hfcore::bind
