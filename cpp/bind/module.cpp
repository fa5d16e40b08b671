// holoforce._core: the Python module of the compiled core (pybind11). Its objects are built by
// holoforce/*/compiled.py from the Python ones, each parameter struct from a mapping of its
// fields (bind/fields.hpp); nothing here is a user-facing API.
#include "../kinematics.hpp"
#include "fields.hpp"

using namespace hfcore;
using namespace hfcore::bind;

void bind_floor(pybind11::module_& mod);  // cpp/floor.cpp: the C++ floor `holoforce bench` times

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
  // dynamics agreement test's probe (one_pass: Kinematics::configure_dynamics' M, C q̇ + g, J, J̇)
  mod.def("probe", [](const std::string& text, const Vec& q, const Vec& dq, int fid,
                      bool one_pass) {
    const Probe p = probe(text, q, dq, fid, one_pass);
    py::dict d;
    d["M"] = p.M, d["g"] = p.g, d["nle"] = p.nle, d["translation"] = p.translation;
    d["rotation"] = p.rotation, d["J"] = p.J, d["J_dot"] = p.J_dot, d["nq"] = p.nq;
    return d;
  }, py::arg("text"), py::arg("q"), py::arg("dq"), py::arg("fid"), py::arg("one_pass") = false);

  bind_signal(mod);
  bind_constraint(mod);
  bind_law(mod);
  bind_plant(mod);
  bind_loop(mod);
  bind_floor(mod);
}
