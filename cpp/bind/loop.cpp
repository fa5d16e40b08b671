// The loop part's binding: RunOptions and Run(law, plant, X0, options, n_steps,
// steps_per_sample), advanced in chunks without the GIL.
#include "../loop.hpp"
#include "fields.hpp"

namespace hfcore::bind {

void bind_loop(py::module_& mod) {
  def_fields<RunOptions>(mod, "RunOptions", "[simulation]'s loop settings (SimulationOptions)");

  py::class_<Run>(mod, "Run")
      .def(py::init<std::shared_ptr<Law>, std::shared_ptr<Plant>, const Vec&, const RunOptions&,
                    long, int>(),
           py::arg("law"), py::arg("plant"), py::arg("X0"), py::arg("options"),
           py::arg("n_steps"), py::arg("steps_per_sample"))
      // closed_loop.ClosedLoop's noise draws (0 rows: none) and force low-pass (0: none)
      .def("measurement", &Run::measurement)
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
      .def("layout", &Run::layout)
      // the log's signals as (n_rows × width) arrays in layout() order, without a copy: the
      // buffer moves to NumPy (one owner for all the arrays); a second call raises
      .def("take_log", [](Run& run) {
        double* data = run.take_log();
        if (data == nullptr) throw std::runtime_error("the run's log was already taken");
        const py::capsule owner(data, [](void* p) { delete[] static_cast<double*>(p); });
        py::list blocks;
        for (size_t b = 0; b < run.block_widths.size(); ++b) {
          const py::ssize_t w = run.block_widths[b];
          blocks.append(py::array_t<double>({py::ssize_t(run.n_rows), w},
                                            {w * py::ssize_t(sizeof(double)),
                                             py::ssize_t(sizeof(double))},
                                            data + run.block_offsets[b], owner));
        }
        return blocks;
      });
}

}  // namespace hfcore::bind
