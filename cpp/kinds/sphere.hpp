// The sphere kind (constraints/sphere.py::SphereConstraint): e = p − c(t), h = ‖e‖ − r,
// G = n̂ᵀ = eᵀ/‖e‖ (varies with p: Ȧ and the drift are its own), ∂h/∂t = −n̂ᵀ ċ.
#pragma once

#include "../constraint.hpp"
#include "../numeric.hpp"

namespace hfcore {

struct SphereParams {
  Vec3 center;
  double radius, min_distance;  // min_distance: sphere.py::MIN_DISTANCE, the record's
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, center), HFCORE_FIELD(a, radius), HFCORE_FIELD(a, min_distance);
  }
};

class SphereSurface final : public Surface {
 public:
  explicit SphereSurface(const SphereParams& params) : p(params) {}
  const SphereParams p;
  int rows() const override { return 1; }
  bool varying_gradient() const override { return true; }
  Vec3 centre(const MotionAt* motion) const {  // SphereConstraint._centre
    return motion == nullptr ? p.center : Vec3(p.center + motion->d);
  }
  void residual(const Vec3& x, const MotionAt* motion, const std::string& who, Vec& h, Mat& G,
                Vec& h_t) const override {
    // SphereConstraint._residual
    const Vec3 c = centre(motion);
    const Vec3 e = x - c;
    const double dist = std::sqrt(e.dot(e));
    if (dist < p.min_distance)
      throw CoreError("ConstraintError", who + ": the contact point is at the sphere's centre " +
                                             py_list(c) + ", where its normal is undefined");
    const Vec3 n = e / dist;
    G = n.transpose();
    h = Vec::Constant(1, dist - p.radius);
    h_t = motion != nullptr ? Vec::Constant(1, -(n.dot(motion->dd))) : Vec::Zero(1);
  }
  void h_tt(const MotionAt&, Vec& out) const override { out.setZero(1); }  // (rates: its own)
  void rates(const Vec3& x, const Mat& Jp, const Mat& Jdp, const Vec& dq, const Mat& G,
             const MotionAt* motion, Values& v) const override {
    // SphereConstraint._rates: ė = J_p q̇ − ċ, ṅ = (ė − (n̂ᵀė) n̂)/‖e‖, a₀ = J̇_p q̇ − c̈,
    // Ȧ = n̂ᵀ J̇_p + ṅᵀ J_p, drift = n̂ᵀ a₀ + ṅᵀ ė
    const Vec3 e = x - centre(motion);
    const double dist = std::sqrt(e.dot(e));
    const Vec3 n = G.row(0).transpose();
    Vec3 edot = Jp * dq;
    if (motion != nullptr) edot = edot - motion->dd;
    const Vec3 ndot = (edot - n.dot(edot) * n) / dist;
    Vec3 a0 = Jdp * dq;
    if (motion != nullptr) a0 = a0 - motion->ddd;
    v.A_dot = (n.transpose() * Jdp + ndot.transpose() * Jp);
    v.drift = Vec::Constant(1, n.dot(a0) + ndot.dot(edot));
  }
};

}  // namespace hfcore
