// Signals: x(t), ẋ(t), ẍ(t) of a reference, a surface motion or a disturbance (signal.cpp).
#pragma once

#include "common.hpp"

namespace hfcore {

// A sum of constants, sinusoids, polynomials, splines and piecewise cubics, element-wise
// (holoforce.signals Constant, Sinusoid, Polynomial, Spline, CubicPieces, Sum;
// constraints/motion.py::_compile). Built term by term by holoforce/compiled.py::core_signal; an empty
// signal (size 0) is none (a constraint at rest, no disturbance).
struct Signal {
  struct Term {
    bool sinusoid = false;
    Vec offset, amplitude, omega, phase;  // a constant has its value in offset
    // kind BASIC: the constant or sinusoid above; POLYNOMIAL: ``coefficients`` = the rows
    // (lowest power first) of x, ẋ, ẍ (Polynomial.coefficients, .derivative_coefficients);
    // SPLINE: scipy's PPoly of a Spline (``breaks``; one (order × size) block per interval,
    // highest power first); CUBIC: CubicPieces (Horner, defined on [start, end] only, else
    // the TrajectoryError "<subject> was built for t in [start, end] s, asked at t = ...")
    enum Kind { BASIC = 0, POLYNOMIAL = 1, SPLINE = 2, CUBIC = 3 };
    int kind = BASIC;
    std::vector<Mat> coefficients;
    std::vector<double> breaks;
    double start = 0.0, end = 0.0;
    std::string subject;
    void pieces(double t, Vec& x, Vec& dx, Vec& ddx) const;  // kinds other than BASIC
  };
  int size = 0;
  std::vector<Term> terms;
  void value(double t, Vec& x, Vec& dx, Vec& ddx) const;  // no allocation once x is sized
  // value's scratch: each piecewise term's (x, ẋ, ẍ), sized at the first call
  mutable std::vector<Vec> piece_x, piece_dx, piece_ddx;
  Vec value(double t) const;  // Sinusoid.value: offset + amplitude sin(ω t + φ)
  Vec first(double t) const;  // Sinusoid.first: amplitude ω cos(ω t + φ)
};

}  // namespace hfcore
