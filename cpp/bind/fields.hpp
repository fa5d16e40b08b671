// One generic binding for the parameter structs (Drake's DefAttributesUsingSerialize): a struct
// that lists its fields in Serialize gets, from that list alone, read-only attributes,
// fields(), choices() (the valid names of its enumerated fields), from_dict(mapping) (every
// field given, no other key) and to_dict(). No field is named here.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <type_traits>

#include "../signal.hpp"

namespace hfcore::bind {

namespace py = pybind11;

// A field's value to and from Python: None is NaN for a number, empty for a vector or a
// matrix, the empty signal for a signal; an enumerator is its name.
template <class F, class = void>
struct Convert {
  static py::object to_py(const F& v) { return py::cast(v); }
  static F from_py(py::handle h) { return h.cast<F>(); }
};
template <>
struct Convert<double> {
  static py::object to_py(double v) { return std::isnan(v) ? py::none() : py::object(py::float_(v)); }
  static double from_py(py::handle h) { return h.is_none() ? NaN : h.cast<double>(); }
};
template <class F>
struct Convert<F, std::enable_if_t<std::is_same_v<F, Vec> || std::is_same_v<F, Mat>>> {
  static py::object to_py(const F& v) { return py::cast(v); }
  static F from_py(py::handle h) { return h.is_none() ? F() : h.cast<F>(); }
};
template <>
struct Convert<Signal> {
  static py::object to_py(const Signal& v) { return v.size ? py::cast(v) : py::none(); }
  static Signal from_py(py::handle h) { return h.is_none() ? Signal() : h.cast<Signal>(); }
};
template <class E>
struct Convert<E, std::enable_if_t<std::is_enum_v<E>>> {
  static py::object to_py(E v) { return py::str(to_name(v)); }
  static E from_py(py::handle h) { return from_name<E>(h.cast<std::string>()); }
};

struct Names {
  std::vector<std::string> names;
  template <class F>
  void Visit(const char* name, F&) {
    names.push_back(name);
  }
};

struct Choices {
  py::dict choices;
  template <class F>
  void Visit(const char* name, F&) {
    if constexpr (std::is_enum_v<F>) {
      py::list valid;
      for (const char* n : EnumNames<F>::names) valid.append(n);
      choices[name] = valid;
    }
  }
};

struct FromDict {
  const py::dict& values;
  const char* what;
  template <class F>
  void Visit(const char* name, F& field) {
    if (!values.contains(name))
      throw py::value_error(std::string(what) + ": no value for the field '" + name + "'");
    try {
      field = Convert<F>::from_py(values[name]);
    } catch (const py::cast_error&) {
      throw py::type_error(std::string(what) + "." + name + ": cannot convert " +
                           std::string(py::repr(values[name])));
    }
  }
};

struct ToDict {
  py::dict values;
  template <class F>
  void Visit(const char* name, F& field) {
    values[name] = Convert<F>::to_py(field);
  }
};

template <class T>
struct Attributes {
  py::class_<T>& cls;
  const T& proto;
  template <class F>
  void Visit(const char* name, F& field) {
    const std::ptrdiff_t offset =
        reinterpret_cast<const char*>(&field) - reinterpret_cast<const char*>(&proto);
    cls.def_property_readonly(name, [offset](const T& self) {
      return Convert<F>::to_py(*reinterpret_cast<const F*>(reinterpret_cast<const char*>(&self) +
                                                             offset));
    });
  }
};

template <class T, class V>
void visit(const T& value, V& visitor) {
  const_cast<T&>(value).Serialize(&visitor);  // (Serialize only reads through a reader)
}

template <class T>
std::vector<std::string> field_names() {
  Names names;
  visit(T{}, names);
  return names.names;
}

// The Python class ``name`` of parameter struct T, its members from T::Serialize.
template <class T>
py::class_<T> def_fields(py::module_& mod, const char* name, const char* doc) {
  py::class_<T> cls(mod, name, doc);
  static const T proto{};
  Attributes<T> attributes{cls, proto};
  visit(proto, attributes);
  cls.def_static("fields", &field_names<T>, "the field names, in order");
  cls.def_static(
      "choices",
      [] {
        Choices c;
        visit(T{}, c);
        return c.choices;
      },
      "the valid names of each enumerated field");
  cls.def_static(
      "from_dict",
      [name](const py::object& mapping) {
        const py::dict values(mapping);
        const auto known = field_names<T>();
        for (auto item : values) {
          const auto key = py::str(item.first).cast<std::string>();
          if (std::find(known.begin(), known.end(), key) == known.end())
            throw py::value_error(std::string(name) + ": the compiled core has no field '" +
                                  key + "'");
        }
        T out{};
        FromDict reader{values, name};
        out.Serialize(&reader);
        return out;
      },
      "the struct of a mapping with every field and no other key");
  cls.def("to_dict", [](const T& self) {
    ToDict d;
    visit(self, d);
    return d.values;
  });
  cls.def("__repr__", [name](const T& self) {
    ToDict d;
    visit(self, d);
    return std::string(name) + std::string(py::repr(d.values));
  });
  return cls;
}

// The binding files of the parts (bind/*.cpp), called by the module (bind/module.cpp).
void bind_signal(py::module_& mod);
void bind_constraint(py::module_& mod);
void bind_law(py::module_& mod);
void bind_plant(py::module_& mod);
void bind_loop(py::module_& mod);

}  // namespace hfcore::bind
