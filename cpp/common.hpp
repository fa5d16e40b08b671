// holoforce's compiled core: the closed loop of the paper's law and the true plant, written
// against Pinocchio's C++ API. Python (holoforce/) is the reference: every function names the
// Python function it mirrors; tests/test_core_kernels.py holds the two to the same numbers at
// random states, tests/test_compiled.py whole runs by their metrics (rfc/0008-performance.md).
//
// The parts (one header and one source file each): signal (references, motions, disturbances),
// constraint with its surface kinds (kinds/), law, plant (with stiction) and loop. Each part
// is a const parameter struct (``...Params``: the fields of the Python record it is built from,
// listed once in ``Serialize``) and the runtime object built from it, whose derived constants
// are computed once at construction and whose scratch buffers live in its ``Work`` (the
// Model/Data split of Pinocchio: parameters never change while a run uses them).
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace hfcore {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Vec3 = Eigen::Vector3d;
using Mat3x = Eigen::Matrix<double, 3, Eigen::Dynamic>;
using Mat6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;  // a frame Jacobian (6 × nv)
using Idx = std::vector<int>;
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr double Inf = std::numeric_limits<double>::infinity();

// An error raised by a kernel; ``kind`` is the Python exception class the Python path raises
// there (ProjectionError, SingularPartitionError, ControlError, NonFiniteError, LinAlgError).
struct CoreError : std::runtime_error {
  std::string kind;
  CoreError(std::string k, const std::string& msg) : std::runtime_error(msg), kind(std::move(k)) {}
};

// An enumerated field: the valid names of E, in the order of its enumerators (EnumNames<E>
// is specialised next to each enum). The bindings convert a name once, when a parameter
// struct is built; no kernel compares strings per call.
template <class E>
struct EnumNames;

#define HFCORE_ENUM_NAMES(E, WHAT, ...)                                       \
  template <>                                                                 \
  struct EnumNames<E> {                                                       \
    static constexpr const char* what = WHAT;                                 \
    static constexpr const char* names[] = {__VA_ARGS__};                     \
    static constexpr std::size_t size = sizeof(names) / sizeof(names[0]);     \
  }

// The enumerator named ``name``; an unknown name is a std::invalid_argument (ValueError in
// Python) naming the field and the valid names.
template <class E>
E from_name(const std::string& name) {
  using N = EnumNames<E>;
  for (std::size_t i = 0; i < N::size; ++i)
    if (name == N::names[i]) return static_cast<E>(i);
  std::string valid;
  for (std::size_t i = 0; i < N::size; ++i) valid += (i ? ", '" : "'") + std::string(N::names[i]) + "'";
  throw std::invalid_argument("unknown " + std::string(N::what) + " '" + name + "' (compiled: " +
                              valid + ")");
}
template <class E>
const char* to_name(E value) {
  return EnumNames<E>::names[static_cast<std::size_t>(value)];
}

// The field list of a parameter struct (Drake's Serialize): ``a->Visit("name", member)`` once
// per field, in order; the bindings (bind/fields.hpp) read it for the attributes, fields(),
// from_dict and to_dict. Optional numbers are NaN when the record's value is None, optional
// vectors and matrices empty.
#define HFCORE_FIELD(a, x) (a)->Visit(#x, x)

// The names of a field list written as one string ("a, b, c" → {"a", "b", "c"}).
inline std::vector<std::string> field_list_names(const char* list) {
  std::vector<std::string> names(1);
  for (const char* c = list; *c; ++c) {
    if (*c == ',') names.emplace_back();
    else if (*c != ' ' && *c != '\n') names.back() += *c;
  }
  return names;
}
template <class A, class... F>
void visit_fields(A* a, const std::vector<std::string>& names, F&... fields) {
  std::size_t i = 0;
  (a->Visit(names[i++].c_str(), fields), ...);  // in order (a fold over the comma operator)
}

// A struct's Serialize from its field list in one line: HFCORE_SERIALIZE(x, y, z) is
// a->Visit("x", x), a->Visit("y", y), a->Visit("z", z).
#define HFCORE_SERIALIZE(...)                                                            \
  template <class A>                                                                     \
  void Serialize(A* a) {                                                                 \
    static const std::vector<std::string> names = ::hfcore::field_list_names(#__VA_ARGS__); \
    ::hfcore::visit_fields(a, names, __VA_ARGS__);                                         \
  }

}  // namespace hfcore
