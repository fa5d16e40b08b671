// The point kind (constraints/point.py::PointConstraint): h = p − c − c_m(t), G = I,
// ∂h/∂t = −ċ_m, ∂²h/∂t² = −c̈_m.
#pragma once

#include "../constraint.hpp"

namespace hfcore {

struct PointParams {
  Vec3 point;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, point);
  }
};

class PointSurface final : public Surface {
 public:
  explicit PointSurface(const PointParams& params) : p(params) {}
  const PointParams p;
  int rows() const override { return 3; }
  void residual(const Vec3& x, const MotionAt* motion, const std::string&, Vec& h, Mat& G,
                Vec& h_t) const override {
    // PointConstraint._residual: h = p − c (− c_m(t)), G = I, ∂h/∂t = −ċ_m
    G = Mat::Identity(3, 3);
    if (motion == nullptr) {
      h = x - p.point;
      h_t = Vec::Zero(3);
      return;
    }
    h = Vec3(x - p.point) - motion->d;
    h_t = -motion->dd;
  }
  void h_tt(const MotionAt& motion, Vec& out) const override {  // PointConstraint._h_tt
    out = -motion.ddd;
  }
};

}  // namespace hfcore
