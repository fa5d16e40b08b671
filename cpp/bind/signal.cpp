// The signal part's binding: a Signal built term by term (holoforce/compiled.py::core_signal).
#include "fields.hpp"

namespace hfcore::bind {

void bind_signal(py::module_& mod) {
  py::class_<Signal>(mod, "Signal")
      .def(py::init([](int size) {
        Signal s;
        s.size = size;
        return s;
      }))
      .def_property_readonly("size", [](const Signal& s) { return s.size; })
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
}

}  // namespace hfcore::bind
