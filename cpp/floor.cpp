// The floor of a compiled step, timed in C++: the Pinocchio calls one controller step and one
// plant right-hand side make (the same list as benchmarks/bench_backends.py's Python-called
// floor), and one RNEA of the same robot as the unit, so that a step reads as "k RNEAs".
// Timed here, without the Python binding between the calls; `holoforce bench` reports them in
// the same run as the compiled step, and (given the compiled law) that step itself timed in
// C++ beside them: Law::compute + Law::derivative at the same states, no binding either.
// Nothing here is used by a simulation.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <memory>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "kinematics_impl.hpp"
#include "law.hpp"
#include "regressor_products.hpp"

namespace py = pybind11;

namespace {

using hfcore::Mat;
using hfcore::Mat6x;
using hfcore::Vec;
constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;

std::vector<Vec> rows_of(const Mat& states) {
  std::vector<Vec> out;
  for (Eigen::Index k = 0; k < states.rows(); ++k) out.emplace_back(states.row(k).transpose());
  return out;
}

// Median µs per call of each function over ``repeat`` repeats of ``number`` calls, the repeats
// interleaved (repeat k of every function before repeat k + 1 of any), after one warm-up each;
// call i gets state i mod S (benchmarks/common.py measure, in C++).
std::vector<double> medians_us(const std::vector<std::function<void(size_t)>>& fns,
                               size_t states, long number, int repeat) {
  std::vector<std::vector<double>> samples(fns.size());
  for (const auto& fn : fns) fn(0);
  for (int r = 0; r < repeat; ++r) {
    for (size_t f = 0; f < fns.size(); ++f) {
      const auto start = std::chrono::steady_clock::now();
      for (long i = 0; i < number; ++i) fns[f](size_t(i) % states);
      const std::chrono::duration<double, std::micro> took =
          std::chrono::steady_clock::now() - start;
      samples[f].push_back(took.count() / double(number));
    }
  }
  std::vector<double> out;
  for (auto& s : samples) {
    std::sort(s.begin(), s.end());
    const size_t n = s.size();
    out.push_back(n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]));
  }
  return out;
}

// The floor of a step (nominal model, its contact frame) and of the plant (true model, frame),
// at the states (rows of Q, DQ): ``psi_calls`` frame Jacobians (ψ*'s φ evaluations), the
// kinematics with rates, the frame Jacobian and its rate, and (``regressor``) the law's
// regressor work: the recursion of its products with ``product_columns`` columns of W
// (``recursive``, options.regressor = "recursive": regressor_products.cpp, Pinocchio's
// forwardKinematics and spatial algebra) or the two joint torque regressors ("explicit"); the
// plant's kinematics with rates, J, J̇, crba, nonLinearEffects. Beside them: one RNEA, one
// joint torque regressor, one recursion, crba and nonLinearEffects alone, and (``law`` given)
// the compiled step itself, "law": Law::compute(t, q, q̇, x) + Law::derivative(·, λ) at the
// states (T, Q, DQ, X rows) with the forces ``lam``, what the binding's law.derivative runs;
// the floor's ψ* evaluations are then the step's own at each state (counted, not psi_calls),
// their mean an entry, "psi_evaluations".
// ``shared_placements`` (the law's share_placements): the step's first ψ* evaluation computes
// every joint's Jacobian and its recursion reads those placements (no kinematics of its own).
std::map<std::string, double> floor_us(const std::string& nominal_text, int fid_n,
                                       const std::string& true_text, int fid_t, const Mat& Q,
                                       const Mat& DQ, int psi_calls, bool regressor,
                                       long number, int repeat, bool recursive,
                                       int product_columns, bool shared_placements,
                                       const std::shared_ptr<hfcore::Law>& law,
                                       const std::optional<Vec>& T_in,
                                       const std::optional<Mat>& X_in,
                                       const std::optional<Vec>& lam_in) {
  // Optional, not Eigen defaults: a default Eigen value is converted to a NumPy array when the
  // module is imported, and `holoforce --version` imports the module without NumPy.
  const Vec T = T_in.value_or(Vec()), lam = lam_in.value_or(Vec());
  const Mat X = X_in.value_or(Mat());
  const auto qs = rows_of(Q), dqs = rows_of(DQ), xs = rows_of(X);
  if (qs.empty() || qs.size() != dqs.size())
    throw std::invalid_argument("floor: Q and DQ need the same, non-zero number of rows");
  if (law && (size_t(T.size()) != qs.size() || xs.size() != qs.size() ||
              X.cols() != law->state_size() || lam.size() != law->m || Q.cols() != law->n))
    throw std::invalid_argument(
        "floor: the law's T, X and lam do not fit the states (a t and an x per row, m forces)");
  auto nominal = hfcore::make_kinematics(nominal_text);
  auto plant = hfcore::make_kinematics(true_text);
  for (const auto* kin : {nominal.get(), plant.get()}) {
    if (Q.cols() != kin->nq() || DQ.cols() != kin->nv())
      throw std::invalid_argument("floor: the states' q and dq do not fit the models");
  }
  if (fid_n < 0 || fid_n >= int(nominal->impl().model.nframes) || fid_t < 0 ||
      fid_t >= int(plant->impl().model.nframes) || psi_calls < 0 || number < 1 || repeat < 1)
    throw std::invalid_argument("floor: a frame, psi_calls, number or repeat out of range");
  const pinocchio::Model& mn = nominal->impl().model;
  pinocchio::Data& dn = nominal->impl().data;
  const pinocchio::Model& mt = plant->impl().model;
  pinocchio::Data& dt = plant->impl().data;
  const Vec zero = Vec::Zero(mn.nv);
  Mat6x J = Mat6x::Zero(6, mn.nv), Jd = Mat6x::Zero(6, mn.nv);
  Mat6x Jt = Mat6x::Zero(6, mt.nv), Jtd = Mat6x::Zero(6, mt.nv);
  pinocchio::FrameIndex fn = pinocchio::FrameIndex(fid_n), ft = pinocchio::FrameIndex(fid_t);
  if (product_columns < 0) throw std::invalid_argument("floor: product_columns < 0");
  const std::string why = hfcore::RegressorProducts::unsupported(*nominal);
  if (recursive && !why.empty()) throw std::invalid_argument("floor: " + why);
  std::unique_ptr<hfcore::RegressorProducts> products;
  if (why.empty()) products = std::make_unique<hfcore::RegressorProducts>(*nominal);
  const Vec pi = Vec::Ones(10 * (mn.njoints - 1));
  const Mat W = Mat::Ones(mn.nv, product_columns), W1 = Mat::Ones(mn.nv, 1);
  Vec y;
  Mat YtW(pi.size(), product_columns), YtW1(pi.size(), 1);
  hfcore::ControlOutput law_out;
  Vec dx;

  // ψ*'s φ evaluations per state: given the law, those its step makes there (counted on its
  // constraint, Constraint::newton_evaluations: Newton's and the one at a certified q_m), so
  // that the floor cannot drift from the step; else psi_calls at every state
  std::vector<int> calls(qs.size(), psi_calls);
  if (law) {
    for (size_t k = 0; k < qs.size(); ++k) {
      const long before = law->constraint->newton_evaluations();
      law->compute(T[Eigen::Index(k)], qs[k], dqs[k], xs[k], law_out);
      calls[k] = int(law->constraint->newton_evaluations() - before);
    }
  }
  // shared_placements (Law::share_placements): ψ*'s first evaluation computes every joint's
  // Jacobian (the placements the recursion then reads: it computes no kinematics of its own)
  const bool share = shared_placements && recursive && regressor;
  auto step = [&](size_t k) {
    const Vec &q = qs[k], &dq = dqs[k];
    for (int i = 0; i < calls[k]; ++i) {
      if (share && i == 0) {
        pinocchio::computeJointJacobians(mn, dn, hfcore::pin_arg(q));
        pinocchio::getFrameJacobian(mn, dn, fn, LWA, J);
      } else {
        pinocchio::computeFrameJacobian(mn, dn, q, fn, LWA, J);
      }
    }
    pinocchio::computeJointJacobiansTimeVariation(mn, dn, hfcore::pin_arg(q), hfcore::pin_arg(dq));
    // (no updateFramePlacements: the compiled step reads only the contact frame's placement,
    // which getFrameJacobian sets; Kinematics::configure(q, &dq, false))
    pinocchio::getFrameJacobian(mn, dn, fn, LWA, J);
    pinocchio::getFrameJacobianTimeVariation(mn, dn, fn, LWA, Jd);
    if (regressor && recursive) {  // (dn is at q: the kinematics with rates above)
      (*products)(q, dq, dq, zero, pi, W, y, YtW,
                  share && calls[k] > 0 ? nominal.get() : nullptr);
    } else if (regressor) {
      pinocchio::computeJointTorqueRegressor(mn, dn, q, dq, zero);
      pinocchio::computeJointTorqueRegressor(mn, dn, q, dq, zero);
    }
  };
  auto plant_rhs = [&](size_t k) {
    const Vec &q = qs[k], &dq = dqs[k];
    pinocchio::computeJointJacobiansTimeVariation(mt, dt, hfcore::pin_arg(q), hfcore::pin_arg(dq));
    pinocchio::updateFramePlacements(mt, dt);
    pinocchio::getFrameJacobian(mt, dt, ft, LWA, Jt);
    pinocchio::getFrameJacobianTimeVariation(mt, dt, ft, LWA, Jtd);
    pinocchio::crba(mt, dt, hfcore::pin_arg(q));
    pinocchio::nonLinearEffects(mt, dt, hfcore::pin_arg(q), hfcore::pin_arg(dq));
  };
  auto rnea = [&](size_t k) {
    pinocchio::rnea(mn, dn, hfcore::pin_arg(qs[k]), hfcore::pin_arg(dqs[k]), hfcore::pin_arg(zero));
  };
  auto one_regressor = [&](size_t k) {
    pinocchio::computeJointTorqueRegressor(mn, dn, qs[k], dqs[k], zero);
  };
  auto one_recursion = [&](size_t k) {  // Y π and Yᵀ w (one column), or nothing
    if (products) (*products)(qs[k], dqs[k], dqs[k], zero, pi, W1, y, YtW1);
  };
  auto law_step = [&](size_t k) {  // bind/law.cpp's derivative, without the binding
    if (!law) return;
    law->compute(T[Eigen::Index(k)], qs[k], dqs[k], xs[k], law_out);
    law->derivative(law_out, lam, dx);
  };
  auto crba = [&](size_t k) { pinocchio::crba(mt, dt, hfcore::pin_arg(qs[k])); };
  auto nle = [&](size_t k) {
    pinocchio::nonLinearEffects(mt, dt, hfcore::pin_arg(qs[k]), hfcore::pin_arg(dqs[k]));
  };

  std::vector<std::string> names = {"step", "plant", "rnea", "regressor",
                                     "crba", "nle",   "recursion"};
  std::vector<std::function<void(size_t)>> fns = {step, plant_rhs, rnea, one_regressor,
                                                  crba, nle,       one_recursion};
  if (law) names.emplace_back("law"), fns.emplace_back(law_step);
  std::vector<double> times;
  {
    py::gil_scoped_release release;  // nothing below touches a Python object
    times = medians_us(fns, qs.size(), number, repeat);
  }
  std::map<std::string, double> out;
  for (size_t i = 0; i < names.size(); ++i) out[names[i]] = times[i];
  if (!products) out["recursion"] = std::numeric_limits<double>::quiet_NaN();
  if (law) {  // the mean of the step's φ evaluations, the floor's psi calls
    double sum = 0.0;
    for (const int c : calls) sum += c;
    out["psi_evaluations"] = sum / double(calls.size());
  }
  return out;
}

}  // namespace

void bind_floor(py::module_& mod) {
  mod.def("floor_us", &floor_us, py::arg("nominal_model"), py::arg("nominal_frame"),
          py::arg("true_model"), py::arg("true_frame"), py::arg("Q"), py::arg("DQ"),
          py::arg("psi_calls"), py::arg("regressor"), py::arg("number"), py::arg("repeat"),
          py::arg("recursive") = false, py::arg("product_columns") = 0,
          py::arg("shared_placements") = false, py::arg("law").none(true) = nullptr,
          py::arg("T") = py::none(), py::arg("X") = py::none(), py::arg("lam") = py::none(),
          "Median µs per call, timed in C++: the step's and the plant's Pinocchio calls, one "
          "RNEA, one joint torque regressor, crba, nonLinearEffects, one recursion of the "
          "regressor's products (NaN: the model has a joint it does not take) and, given a "
          "compiled Law with a t and an x per state and the forces lam, its step "
          "(compute + derivative) as 'law', the floor's psi evaluations then the step's own "
          "at each state (their mean: 'psi_evaluations'); shared_placements: the step's "
          "recursion reads the placements of its first psi evaluation (cpp/floor.cpp).");
}
