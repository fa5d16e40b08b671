// The loop part (loop.hpp): ClosedLoop.rhs, the zero-order hold, the integrators, the log rows
// and closed_loop.run's stepping with its divergence checks.
#include "loop.hpp"

#include "numeric.hpp"

namespace hfcore {

Run::Run(std::shared_ptr<Law> law_, std::shared_ptr<Plant> plant_, const Vec& X0,
         const RunOptions& options, long steps, int steps_per_sample)
    : law(std::move(law_)),
      plant(std::move(plant_)),
      opt(options),
      n_steps(steps),
      per_sample(steps_per_sample),
      n(plant->n),
      m(plant->m),
      nc(law->state_size()),
      X(X0) {
  if (X.size() < 2 * n + nc)
    throw std::invalid_argument("the initial state needs 2n + the controller's state entries");
  capacity = n_steps / opt.log_every + 2;
  long offset = 0;
  block_widths = layout();
  for (const int width : block_widths) {
    block_offsets.push_back(offset);
    offset += capacity * width;
  }
  log.reset(new double[size_t(offset)]);  // uninitialised: each row is written before it is read
}

double* Run::take_log() { return log.release(); }

void Run::measurement(const Mat& draws, double omega) {
  has_noise = draws.rows() > 0;
  noise_draws = draws;
  noise_next = 0;
  nl = omega > 0.0 ? m : 0;
  lowpass_omega = omega;
}

void Run::draw_noise() {  // ClosedLoop.draw_noise: the next draw, held until the next call
  if (!has_noise) return;
  if (noise_next >= noise_draws.rows())
    throw CoreError("SimulationError", "the run needs more measurement-noise draws than the " +
                                           std::to_string(noise_draws.rows()) + " it was given");
  const auto row = noise_draws.row(noise_next++);
  w.nz_q = row.head(n).transpose();
  w.nz_dq = row.segment(n, n).transpose();
  w.nz_lam = row.tail(m).transpose();
}

void Run::control(double t, const Vec& q, const Vec& dq, const Vec& xc, ControlOutput& out) {
  // ClosedLoop._control: q, q̇ = q + n_q, q̇ + n_q̇ when there is noise
  if (!has_noise) {
    law->compute(t, q, dq, xc, out);
    return;
  }
  w.q_meas = q + w.nz_q;
  w.dq_meas = dq + w.nz_dq;
  law->compute(t, w.q_meas, w.dq_meas, xc, out);
}

void Run::rhs(double t, const Vec& X, bool is_held, Eval& ev, Vec& dX) {
  // ClosedLoop.rhs, into dX
  Vec &q = w.q, &dq = w.dq;
  q = X.head(n);
  dq = X.segment(n, n);
  if (is_held) {
    ev.held = &held;  // read in place: no copy of the held output per evaluation
  } else {
    ev.held = nullptr;
    w.xc = X.segment(2 * n, nc);
    control(t, q, dq, w.xc, ev.out);
  }
  PlantSolution& sol = w.sol;
  plant->solve(t, q, dq, ev.output().tau, sol);
  ev.lam = sol.lam;
  if (nl)
    ev.lam_meas = X.segment(2 * n + nc, nl);  // the sensor's state λ_s
  else
    ev.lam_meas = sol.lam;
  if (has_noise) ev.lam_meas += w.nz_lam;  // lam_meas + n_λ
  ev.phi = sol.phi;
  dX.resize(X.size());
  dX.head(n) = dq;
  dX.segment(n, n) = sol.ddq;
  if (nc) {
    if (is_held) {
      dX.segment(2 * n, nc).setZero();
    } else {
      law->derivative(ev.out, ev.lam_meas, w.dxc);
      dX.segment(2 * n, nc) = w.dxc;
    }
  }
  if (nl)  // ForceLowPass.derivative: ω_c (λ − λ_s)
    dX.segment(2 * n + nc, nl) = lowpass_omega * (sol.lam - X.segment(2 * n + nc, nl));
}

void Run::sample(double t, Vec& X, double period) {
  // ClosedLoop.sample: zero-order hold, x_c ← x_c + T ẋ_c (X in place)
  w.q = X.head(n);
  w.dq = X.segment(n, n);
  w.xc = X.segment(2 * n, nc);
  control(t, w.q, w.dq, w.xc, held);
  if (!nc) return;
  Eval& ev = w.ev_sample;
  rhs(t, X, true, ev, w.dXs);
  law->derivative(held, ev.lam_meas, w.dxc);
  X.segment(2 * n, nc) = X.segment(2 * n, nc) + period * w.dxc;
}

void Run::step(double t, const Vec& X, double h, const Vec& first, bool is_held, Vec& out) {
  // integrator.py: RK4.step, RK2.step, SemiImplicitEuler.step (out must not alias X)
  Eval& ev = w.ev_step;
  Vec& Xs = w.Xs;
  if (opt.integrator == Integrator::rk4) {
    const Vec& k1 = first;
    Vec &k2 = w.k2, &k3 = w.k3, &k4 = w.k4;
    Xs = X + (0.5 * h) * k1;
    rhs(t + 0.5 * h, Xs, is_held, ev, k2);
    Xs = X + (0.5 * h) * k2;
    rhs(t + 0.5 * h, Xs, is_held, ev, k3);
    Xs = X + h * k3;
    rhs(t + h, Xs, is_held, ev, k4);
    out = X + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    return;
  }
  if (opt.integrator == Integrator::rk2) {
    Vec& k2 = w.k2;
    Xs = X + (0.5 * h) * first;
    rhs(t + 0.5 * h, Xs, is_held, ev, k2);
    out = X + h * k2;
    return;
  }
  out = X + h * first;
  out.head(n) = X.head(n) + h * out.segment(n, n);
}

std::vector<int> Run::layout() const {
  // t, q, dq, lam, lam_d, q1d, dq1d, tau, theta_hat, e_m, s, e_f, phi, lam_meas, v_a, then the
  // extension's: lam_int (computed torque), force_integral, or η and θ̂_n (normal_adaptive)
  const int n1 = n - m, r = law->r;
  std::vector<int> widths{1, n, n, m, m, n1, n1, n, r, n1, n1, m, m, m, n1};
  if (law->computed_torque || law->force_extension == ForceExtension::integral ||
      law->force_extension == ForceExtension::normal_adaptive)
    widths.push_back(m);
  if (!law->computed_torque && law->force_extension == ForceExtension::normal_adaptive)
    widths.push_back(r);
  return widths;
}

int Run::row_size() const {
  int size = 0;
  for (const int width : layout()) size += width;
  return size;
}

void Run::append_row(double t, const Vec& X, const Eval& ev) {
  // ClosedLoop.row: the references from the law when it evaluated them at this t
  const ControlOutput& o = ev.output();
  const Vec *q1d = &o.q1d, *dq1d = &o.dq1d, *lam_d = &o.lam_d;
  if (o.t != t) {
    law->q1d.value(t, w.q1d, w.dq1d, w.s1);
    law->lambda_d.value(t, w.lam_d, w.s1, w.s2);
    q1d = &w.q1d, dq1d = &w.dq1d, lam_d = &w.lam_d;
  }
  take(X, plant->constraint->p.q1, w.q1);  // q1 of q = X[:n]
  Vec& e_m = w.e_m;
  e_m = *q1d - w.q1;
  if (log == nullptr || n_rows >= capacity)
    throw CoreError("RuntimeError", "the run's log is full or was taken");
  size_t block = 0;  // the signal put() writes: row n_rows of its block
  auto put = [&](const double* v, Eigen::Index size) {
    if (size != block_widths[block])
      throw CoreError("RuntimeError", "log signal " + std::to_string(block) + " has " +
                                          std::to_string(size) + " entries, its block " +
                                          std::to_string(block_widths[block]));
    std::copy(v, v + size, log.get() + block_offsets[block++] + n_rows * size);
  };
  auto put_vec = [&](const Vec& v) { put(v.data(), v.size()); };
  put(&t, 1);
  put(X.data(), n);      // q
  put(X.data() + n, n);  // q̇
  put_vec(ev.lam);
  put_vec(*lam_d);
  put_vec(*q1d);
  put_vec(*dq1d);
  put_vec(o.tau);
  put_vec(o.theta_hat);
  put_vec(e_m);
  put_vec(o.s);
  put_vec(o.e_f);
  put_vec(ev.phi);
  put_vec(ev.lam_meas);
  put_vec(o.v_a);
  // the extension's signals (law.py: force_integral; normal_feedforward, theta_hat_normal)
  if (law->computed_torque) {
    put_vec(o.eta);  // lam_int
  } else {
    if (law->force_extension == ForceExtension::integral ||
        law->force_extension == ForceExtension::normal_adaptive)
      put_vec(o.eta);
    if (law->force_extension == ForceExtension::normal_adaptive) put_vec(o.theta_n);
  }
  ++n_rows;
}

std::string Run::problem(const Vec& first, const Eval& ev) const {  // closed_loop._problem
  if (!finite(first) || !finite(ev.lam)) return "the accelerations or λ are not finite";
  const double resid = max_abs(ev.phi);
  if (!(resid <= opt.max_residual))
    return "|φ_true| = " + fmt("%.3g", resid) + " exceeds max_residual = " +
           fmt("%g", opt.max_residual);
  const double peak = max_abs(ev.output().tau);
  if (!(peak <= opt.max_torque))
    return "|τ| = " + fmt("%.3g", peak) + " exceeds max_torque = " + fmt("%g", opt.max_torque);
  return "";
}

long Run::advance(long max_steps) {
  // closed_loop.run's loop body; stops after max_steps steps, at the end or at a failure
  const double h = opt.step;
  const double period = per_sample * h;
  long taken = 0;
  try {
    while (!done && taken < max_steps) {
      t = opt.t0 + k * h;
      if (!finite(X)) {
        status = "diverged", message = "the state is not finite (NaN or infinity)";
        done = true;
        break;
      }
      const bool is_held = per_sample > 0;
      if (is_held && k % per_sample == 0 && k < n_steps) {
        draw_noise();
        sample(t, X, period);
      } else if (!is_held) {
        draw_noise();
      }
      Eval& ev = w.ev;
      Vec& first = w.first;
      rhs(t, X, is_held, ev, first);
      const bool last = k == n_steps;
      const std::string prob = problem(first, ev);
      if (!prob.empty() || last || k % opt.log_every == 0) append_row(t, X, ev);
      if (!prob.empty()) {
        status = "diverged", message = prob;
        done = true;
        break;
      }
      if (last) {
        done = true;
        break;
      }
      step(t, X, h, first, is_held, w.next);
      X.swap(w.next);
      ++k;
      ++taken;
      if (opt.project_every_step && finite(X)) {
        Vec &q = w.pq, &dq = w.pdq;
        q = X.head(n);
        dq = X.segment(n, n);
        plant->project(q, dq, opt.t0 + k * h);
        X.head(n) = q;
        X.segment(n, n) = dq;
      }
    }
  } catch (const CoreError& exc) {
    status = exc.kind, message = exc.what();
    done = true;
  } catch (const std::exception& exc) {
    status = "RuntimeError", message = exc.what();
    done = true;
  }
  return taken;
}

}  // namespace hfcore
