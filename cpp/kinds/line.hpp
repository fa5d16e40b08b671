// The line kind (constraints/line.py::LineConstraint): h = Nᵀ (p − c_m(t)) − Nᵀ c, G = Nᵀ
// (2×3, N: the two normals as columns), ∂h/∂t = −Nᵀ ċ_m, ∂²h/∂t² = −Nᵀ c̈_m.
#pragma once

#include "../constraint.hpp"

namespace hfcore {

struct LineParams {
  Mat normals;         // N (3×2)
  Vec normal_offsets;  // Nᵀ c (2)
  template <class A>
  void Serialize(A* a) {
    HFCORE_FIELD(a, normals), HFCORE_FIELD(a, normal_offsets);
  }
};

class LineSurface final : public Surface {
 public:
  explicit LineSurface(const LineParams& params)
      : p(params), normals_t(params.normals.transpose()) {
    if (p.normals.rows() != 3 || p.normals.cols() != 2 || p.normal_offsets.size() != 2)
      throw std::invalid_argument("line: normals must be 3×2 and normal_offsets of size 2");
  }
  const LineParams p;
  const Mat normals_t;  // Nᵀ (2×3)
  int rows() const override { return 2; }
  void residual(const Vec3& x, const MotionAt* motion, const std::string&, Vec& h, Mat& G,
                Vec& h_t) const override {
    // LineConstraint._residual: h = Nᵀ p − Nᵀ c (at rest), Nᵀ (p − c_m) − Nᵀ c, ∂h/∂t = −Nᵀ ċ_m
    G = normals_t;
    if (motion == nullptr) {
      h = normals_t * x - p.normal_offsets;
      h_t = Vec::Zero(2);
      return;
    }
    h = normals_t * Vec3(x - motion->d) - p.normal_offsets;
    h_t = -(normals_t * motion->dd);
  }
  void h_tt(const MotionAt& motion, Vec& out) const override {  // LineConstraint._h_tt
    out = -(normals_t * motion.ddd);
  }
};

}  // namespace hfcore
