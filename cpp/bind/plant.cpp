// The plant part's binding: its parameter structs and Plant(constraint, model, params,
// unstructured, friction, tangential friction, disturbance); None for a part it does not have.
#include "../plant.hpp"
#include "fields.hpp"

namespace hfcore::bind {

void bind_plant(py::module_& mod) {
  def_fields<PlantParams>(mod, "PlantParams", "the Baumgarte stabilisation and the projection");
  def_fields<UnstructuredParams>(mod, "UnstructuredParams", "[plant.unstructured]");
  def_fields<JointFrictionParams>(mod, "JointFrictionParams", "[plant.friction], resolved");
  def_fields<TangentialFrictionParams>(mod, "TangentialFrictionParams",
                                       "[plant.tangential_friction], resolved");

  py::class_<Plant, std::shared_ptr<Plant>>(mod, "Plant")
      .def(py::init([](std::shared_ptr<Constraint> c, const std::string& model_text,
                       const PlantParams& params, const UnstructuredParams& unstructured,
                       const std::optional<JointFrictionParams>& friction,
                       const std::optional<TangentialFrictionParams>& tangential,
                       const std::optional<Signal>& disturbance) {
             return std::make_shared<Plant>(c, make_kinematics(model_text), params, unstructured,
                                            friction, tangential,
                                            disturbance ? *disturbance : Signal());
           }),
           py::arg("constraint"), py::arg("model_text"), py::arg("params"),
           py::arg("unstructured"), py::arg("friction"), py::arg("tangential_friction"),
           py::arg("disturbance"))
      .def_property_readonly("friction", [](const Plant& p) { return p.friction; })
      .def_property_readonly("tangential_friction", [](const Plant& p) { return p.tangential; })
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
}

}  // namespace hfcore::bind
