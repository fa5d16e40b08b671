// The plane kind (constraints/plane.py::PlaneConstraint): h = n·p − (c + d(t)), G = nᵀ, ∂h/∂t
// = −ḋ, ∂²h/∂t² = −d̈ (d(t): the motion along n).
#pragma once

#include "../constraint.hpp"

namespace hfcore {

struct PlaneParams {
  Vec3 normal;
  double offset;
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, normal), HFCORE_FIELD(a, offset);
  }
};

class PlaneSurface final : public Surface {
 public:
  explicit PlaneSurface(const PlaneParams& params) : p(params) {}
  const PlaneParams p;
  int rows() const override { return 1; }
  void residual(const Vec3& x, const MotionAt* motion, const std::string&, Vec& h, Mat& G,
                Vec& h_t) const override {
    // PlaneConstraint._residual / _at
    G = p.normal.transpose();
    h.resize(1);
    h_t.setZero(1);
    if (motion == nullptr) {
      h[0] = p.normal.dot(x) - p.offset;
      return;
    }
    h[0] = p.normal.dot(x) - (p.offset + motion->d[0]);
    h_t[0] = -motion->dd[0];
  }
  void h_tt(const MotionAt& motion, Vec& out) const override {  // PlaneConstraint._h_tt
    out.resize(1);
    out[0] = -motion.ddd[0];
  }
};

}  // namespace hfcore
