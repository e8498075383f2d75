// What every options struct of the core generates from its field list
// (X(type, name, default, domain, unit, description)): the domain check of
// each field, the type-checked reading of a JSON value, JSON writing and
// equality. A field may be a nested options struct, which provides
// validate(where), static fromJson(json, where) and toJson (ControlOptions in
// AoRrtOptions). Used by rover_params.cpp, control_options.cpp and
// aorrt_options.cpp; the bindings generate the Python view from the same
// lists (cpp/bindings/options_binding.hpp).
#pragma once

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "riskplan/base/option_domain.hpp"

namespace riskplan::base {

[[noreturn]] inline void fail(const std::string& where, const std::string& name, const std::string& problem) {
  throw std::invalid_argument(where + name + ": " + problem);
}

/// A number field against its domain; a nested options struct validates itself under "<where><name>.".
template <typename T>
void check(const T& value, const char* domain, const std::string& where, const std::string& name) {
  if constexpr (std::is_arithmetic_v<T>) {
    const std::string problem = domainProblem(domain, static_cast<double>(value));
    if (!problem.empty()) fail(where, name, problem);
  } else {
    value.validate(where + name + ".");
  }
}

/// A field's value from JSON, type-checked: integers must be integral and representable (no wrap-around of a
/// negative seed, no truncation of 1e20), reals finite; a nested options struct from its JSON object.
template <typename T>
T fromJson(const nlohmann::json& v, const std::string& where, const std::string& name) {
  if constexpr (!std::is_arithmetic_v<T>) {
    return T::fromJson(v, where + name + ".");
  } else {
    if (!v.is_number() || v.is_boolean()) fail(where, name, "must be a number");
    if constexpr (std::is_integral_v<T>) {
      if (!v.is_number_integer()) fail(where, name, "must be an integer");
      if (v.is_number_unsigned()) {
        const auto u = v.get<unsigned long long>();
        if (u > static_cast<unsigned long long>(std::numeric_limits<T>::max())) fail(where, name, "is too large");
      } else {
        const auto i = v.get<long long>();
        if (i < 0 && std::is_unsigned_v<T>) fail(where, name, "must be >= 0");
        if (std::is_signed_v<T> && (i < static_cast<long long>(std::numeric_limits<T>::min()) ||
                                    i > static_cast<long long>(std::numeric_limits<T>::max())))
          fail(where, name, "is out of range");
      }
      return v.get<T>();
    } else {
      const T x = v.get<T>();
      if (!std::isfinite(x)) fail(where, name, "must be finite");
      return x;
    }
  }
}

/// A field as JSON (a nested struct as its object).
template <typename T>
nlohmann::json toJsonValue(const T& value) {
  if constexpr (std::is_arithmetic_v<T>) return value;
  else return toJson(value);
}

}  // namespace riskplan::base

/// The body of Options::validate(where), of Options fromJson(j, where) and of toJson(o), from a field list.
#define RISKPLAN_OPTION_CHECK_(type, name, def_, domain, unit, doc) \
  ::riskplan::base::check<type>(name, domain, where, #name);
#define RISKPLAN_OPTION_FROM_JSON_(type, name, def_, domain, unit, doc)              \
  if (it.key() == #name) {                                                           \
    o.name = ::riskplan::base::fromJson<type>(it.value(), where_, #name); \
    found = true;                                                                    \
  }
#define RISKPLAN_OPTION_TO_JSON_(type, name, def_, domain, unit, doc) \
  j[#name] = ::riskplan::base::toJsonValue<type>(o.name);
#define RISKPLAN_OPTION_EQUAL_(type, name, def_, domain, unit, doc) equal = equal && name == o.name;

#define RISKPLAN_OPTIONS_FROM_JSON(Type, FIELDS, j, where)                                            \
  [&] {                                                                                              \
    const std::string where_ = (where);                                                              \
    if (!(j).is_object())                                                                            \
      throw std::invalid_argument(where_.substr(0, where_.size() - 1) + ": expected a JSON object");  \
    Type o;                                                                                          \
    for (auto it = (j).begin(); it != (j).end(); ++it) {                                             \
      bool found = false;                                                                            \
      FIELDS(RISKPLAN_OPTION_FROM_JSON_)                                                             \
      if (!found) throw std::invalid_argument(where_ + it.key() + ": unknown key");                 \
    }                                                                                                \
    o.validate(where_);                                                                              \
    return o;                                                                                        \
  }()
