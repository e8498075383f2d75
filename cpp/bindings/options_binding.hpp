// Binds an options struct described by an X-macro field list
// (X(type, name, default, domain, unit, description)): keyword constructor
// (unknown keys rejected, validate() called), one property per field with its
// domain and unit in the docstring, fields() table, to_dict(), __eq__, pickling
// and __repr__, all from the one list. A nested options struct (AoRrtOptions::control)
// is given as its object or as a dict of its fields, and to_dict() writes it as a dict.
#pragma once

#include <pybind11/pybind11.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <type_traits>

#include "riskplan/planning/control_options.hpp"

namespace riskplan::bindings {

/// A field value from Python: a nested ControlOptions also from a dict of its fields.
template <class T>
T optionFromPython(pybind11::handle value) {
  if constexpr (std::is_same_v<T, planning::ControlOptions>) {
    if (pybind11::isinstance<pybind11::dict>(value)) {
      pybind11::object type = pybind11::module_::import("riskplan._core").attr("ControlOptions");
      return type(**pybind11::reinterpret_borrow<pybind11::dict>(value)).template cast<T>();
    }
  }
  return value.cast<T>();
}

/// A field value for to_dict(): a nested ControlOptions as a dict.
template <class T>
pybind11::object optionToPython(const T& value) {
  if constexpr (std::is_same_v<T, planning::ControlOptions>) {
    return pybind11::cast(value).attr("to_dict")();
  } else {
    return pybind11::cast(value);
  }
}

template <class T>
void optionRepr(std::ostream& s, const T& value) {
  if constexpr (std::is_same_v<T, planning::ControlOptions>) {
    s << pybind11::str(pybind11::repr(pybind11::cast(value))).template cast<std::string>();
  } else {
    s << value;
  }
}

}  // namespace riskplan::bindings

#define RISKPLAN_BIND_OPTIONS(cls, Type, FIELDS, FROM_JSON)                                              \
  do {                                                                                                   \
    auto& cls_ref_ = cls;                                                                                \
    using Opt_ = Type;                                                                                   \
    auto with_ = [](Type o, const pybind11::kwargs& kwargs) {                                            \
      for (auto item : kwargs) {                                                                         \
        const std::string key = pybind11::str(item.first);                                               \
        bool found = false;                                                                              \
        FIELDS(RISKPLAN_BIND_KW_)                                                                        \
        if (!found) throw pybind11::value_error(#Type ": unknown field '" + key + "'");                 \
      }                                                                                                  \
      o.validate();                                                                                      \
      return o;                                                                                          \
    };                                                                                                   \
    cls.def(pybind11::init([with_](const pybind11::kwargs& kwargs) { return with_(Type{}, kwargs); }));  \
    cls.def("replace", [with_](const Type& o, const pybind11::kwargs& kwargs) { return with_(o, kwargs); }, \
            "A copy with the given fields changed (validated).");                                       \
    FIELDS(RISKPLAN_BIND_PROP_)                                                                          \
    cls.def_static("fields", [] {                                                                        \
      pybind11::list out;                                                                                \
      FIELDS(RISKPLAN_BIND_ROW_)                                                                         \
      return out;                                                                                        \
    }, "[(name, default, domain, unit, description), ...] for every field; domain is an interval such as " \
       "'(0, 1]' ('' for a nested options struct).");                                                   \
    cls.def("validate", [](const Type& o) { o.validate(); });                                           \
    cls.def("to_dict", [](const Type& o) {                                                               \
      pybind11::dict d;                                                                                  \
      FIELDS(RISKPLAN_BIND_DICT_)                                                                        \
      return d;                                                                                          \
    });                                                                                                  \
    cls.def("__eq__", [](const Type& a, const Type& b) { return a == b; }, pybind11::is_operator());     \
    cls.def("__hash__", [](const Type& o) {                                                              \
      return pybind11::hash(pybind11::str(toJson(o).dump()));                                            \
    });                                                                                                  \
    cls.def(pybind11::pickle([](const Type& o) { return toJson(o).dump(); },                             \
                             [](const std::string& s) { return FROM_JSON(nlohmann::json::parse(s)); }));  \
    cls.def("__repr__", [](const Type& o) {                                                              \
      std::ostringstream s;                                                                              \
      s.precision(12);                                                                                   \
      s << #Type "(";                                                                                    \
      const char* sep = "";                                                                              \
      FIELDS(RISKPLAN_BIND_REPR_)                                                                        \
      s << ")";                                                                                          \
      return s.str();                                                                                    \
    });                                                                                                  \
  } while (0)

#define RISKPLAN_BIND_KW_(type, name, def, domain, unit, doc) \
  if (key == #name) { o.name = ::riskplan::bindings::optionFromPython<type>(item.second); found = true; }
#define RISKPLAN_BIND_PROP_(type, name, def, domain, unit, doc) \
  cls_ref_.def_readonly(#name, &Opt_::name, doc " (" unit "; domain " domain ")");
#define RISKPLAN_BIND_ROW_(type, name, def, domain, unit, doc) \
  out.append(pybind11::make_tuple(#name, type(def), domain, unit, doc));
#define RISKPLAN_BIND_DICT_(type, name, def, domain, unit, doc) d[#name] = ::riskplan::bindings::optionToPython(o.name);
#define RISKPLAN_BIND_REPR_(type, name, def, domain, unit, doc) \
  s << sep << #name "="; ::riskplan::bindings::optionRepr(s, o.name); sep = ", ";
