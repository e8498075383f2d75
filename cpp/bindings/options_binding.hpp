// Binds an options struct described by an X-macro field list: keyword
// constructor (unknown keys rejected, validate() called), one property per
// field with its unit in the docstring, fields() table, to_dict() and
// __repr__, all from the one list.
#pragma once

#include <pybind11/pybind11.h>

#include <sstream>
#include <string>

#define RISKPLAN_BIND_OPTIONS(cls, Type, FIELDS)                                                         \
  do {                                                                                                   \
    auto& cls_ref_ = cls;                                                                                \
    using Opt_ = Type;                                                                                   \
    cls.def(pybind11::init([](pybind11::kwargs kwargs) {                                                 \
      Type o;                                                                                            \
      for (auto item : kwargs) {                                                                         \
        const std::string key = pybind11::str(item.first);                                               \
        bool found = false;                                                                              \
        FIELDS(RISKPLAN_BIND_KW_)                                                                        \
        if (!found) throw pybind11::value_error(#Type ": unknown field '" + key + "'");                 \
      }                                                                                                  \
      o.validate();                                                                                      \
      return o;                                                                                          \
    }));                                                                                                 \
    FIELDS(RISKPLAN_BIND_PROP_)                                                                          \
    cls.def_static("fields", [] {                                                                        \
      pybind11::list out;                                                                                \
      FIELDS(RISKPLAN_BIND_ROW_)                                                                         \
      return out;                                                                                        \
    }, "[(name, default, unit, description), ...] for every field.");                                   \
    cls.def("validate", &Type::validate);                                                                \
    cls.def("to_dict", [](const Type& o) {                                                               \
      pybind11::dict d;                                                                                  \
      FIELDS(RISKPLAN_BIND_DICT_)                                                                        \
      return d;                                                                                          \
    });                                                                                                  \
    cls.def("__repr__", [](const Type& o) {                                                              \
      std::ostringstream s;                                                                              \
      s << #Type "(";                                                                                    \
      const char* sep = "";                                                                              \
      FIELDS(RISKPLAN_BIND_REPR_)                                                                        \
      s << ")";                                                                                          \
      return s.str();                                                                                    \
    });                                                                                                  \
  } while (0)

#define RISKPLAN_BIND_KW_(type, name, def, unit, doc) \
  if (key == #name) { o.name = item.second.cast<type>(); found = true; }
#define RISKPLAN_BIND_PROP_(type, name, def, unit, doc) cls_ref_.def_readwrite(#name, &Opt_::name, doc " (" unit ")");
#define RISKPLAN_BIND_ROW_(type, name, def, unit, doc) out.append(pybind11::make_tuple(#name, type(def), unit, doc));
#define RISKPLAN_BIND_DICT_(type, name, def, unit, doc) d[#name] = o.name;
#define RISKPLAN_BIND_REPR_(type, name, def, unit, doc) s << sep << #name "=" << o.name; sep = ", ";
