// The loop part: the closed loop of the law and the plant and its integration
// (simulation/closed_loop.py::ClosedLoop and closed_loop.run, integrator.py), run in chunks
// so that Python can report progress and take Ctrl-C between them (loop.cpp).
#pragma once

#include "law.hpp"
#include "plant.hpp"

namespace hfcore {

enum class Integrator { rk4, rk2, semi_implicit_euler };  // integrator.py::INTEGRATORS
HFCORE_ENUM_NAMES(Integrator, "integrator", "rk4", "rk2", "semi_implicit_euler");

// [simulation]'s loop settings (closed_loop.py::SimulationOptions); its derived step counts
// (n_steps, steps_per_sample) are the record's own and are passed beside it.
struct RunOptions {
  double duration, step, control_rate, max_residual, max_torque, t0;
  Integrator integrator;
  int log_every;
  bool project_every_step;
  HFCORE_SERIALIZE(duration, step, control_rate, integrator, log_every, max_residual, max_torque,
                   project_every_step, t0)
};

class Run {
 public:
  Run(std::shared_ptr<Law> law, std::shared_ptr<Plant> plant, const Vec& X0,
      const RunOptions& options, long n_steps, int steps_per_sample);
  const std::shared_ptr<Law> law;
  const std::shared_ptr<Plant> plant;
  const RunOptions opt;
  const long n_steps;
  const int per_sample;
  const int n, m, nc;
  // Measurement noise (ClosedLoop.draw_noise, noise.py::MeasurementNoise.sample): the draws
  // Python made with the run's own generator, one row [n_q, n_q̇, n_λ] per draw, taken in the
  // order closed_loop.run draws them (one per control sample, or one per step); the current
  // draw is held until the next one. The force sensor's low-pass (noise.py::ForceLowPass): λ_s
  // after x_c in X (nl = m entries), λ̇_s = ω_c (λ − λ_s); ω_c = 0 without it.
  void measurement(const Mat& noise_draws, double lowpass_omega);
  long advance(long max_steps);  // closed_loop.run's loop, at most max_steps steps
  int row_size() const;
  // the log's signals in row order (t, q, dq, λ, ...: their widths; see append_row)
  std::vector<int> layout() const;
  // the run's state: X, step k, time t; status after advance(): "" running or finished,
  // "diverged" (a _problem) or an error kind, with its message
  Vec X;
  long k = 0;
  double t = 0.0;
  bool done = false;
  std::string status, message;
  // The log, one block per signal of layout(): block b holds ``capacity`` rows of its width,
  // row i at block_offset(b) + i · width, so that each signal is one contiguous (rows × width)
  // array that Python takes without a copy (take_log). The capacity is the most rows a run
  // logs (n_steps / log_every + 2), allocated once.
  long n_rows = 0;
  long capacity = 0;
  std::unique_ptr<double[]> log;  // null once taken
  std::vector<long> block_offsets;  // per signal of layout()
  std::vector<int> block_widths;
  double* take_log();  // the log's buffer, now the caller's (delete[]); null if taken

 private:
  struct Eval {
    ControlOutput out;  // the law's output at this evaluation (rhs without the hold)
    const ControlOutput* held = nullptr;  // under the zero-order hold: the held output
    const ControlOutput& output() const { return held != nullptr ? *held : out; }
    Vec lam, lam_meas, phi;
  };
  bool has_noise = false;
  Mat noise_draws;
  long noise_next = 0;
  int nl = 0;
  double lowpass_omega = 0.0;
  ControlOutput held;
  void draw_noise();
  // ClosedLoop._control: the law at the measured (q + n_q, q̇ + n_q̇)
  void control(double t, const Vec& q, const Vec& dq, const Vec& xc, ControlOutput& out);
  void rhs(double t, const Vec& X, bool is_held, Eval& ev, Vec& dX);  // ClosedLoop.rhs
  void sample(double t, Vec& X, double period);                      // ClosedLoop.sample
  void append_row(double t, const Vec& X, const Eval& ev);           // ClosedLoop.row
  std::string problem(const Vec& first, const Eval& ev) const;       // closed_loop._problem
  void step(double t, const Vec& X, double h, const Vec& first, bool is_held,
            Vec& out);  // integrator.py
  // Scratch buffers of the loop (see Constraint::Work)
  struct Work {
    Eval ev, ev_step, ev_sample;
    Vec q, dq, xc, dxc, first, next, k2, k3, k4, Xs, dXs, pq, pdq;
    PlantSolution sol;
    Vec q1d, dq1d, lam_d, q1, e_m, s1, s2;     // append_row
    Vec nz_q, nz_dq, nz_lam, q_meas, dq_meas;  // the held noise draw, the measured (q, q̇)
  };
  Work w;
};

}  // namespace hfcore
