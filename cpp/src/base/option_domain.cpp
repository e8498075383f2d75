#include "riskplan/base/option_domain.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace riskplan::base {
namespace {

double bound(const std::string& text, const std::string& whole) {
  std::size_t a = text.find_first_not_of(' '), b = text.find_last_not_of(' ');
  if (a == std::string::npos) throw std::logic_error("option domain '" + whole + "': empty bound");
  const std::string t = text.substr(a, b - a + 1);
  if (t == "inf" || t == "+inf") return std::numeric_limits<double>::infinity();
  if (t == "-inf") return -std::numeric_limits<double>::infinity();
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != t.size()) throw std::logic_error("option domain '" + whole + "': bad bound '" + t + "'");
  return v;
}

}  // namespace

bool Domain::contains(double v) const {
  if (std::isnan(v)) return false;
  const bool above = lo_open || std::isinf(lo) ? v > lo : v >= lo;
  const bool below = hi_open || std::isinf(hi) ? v < hi : v <= hi;
  return above && below;
}

Domain parseDomain(const std::string& text) {
  const std::size_t comma = text.find(',');
  if (text.size() < 5 || comma == std::string::npos || (text.front() != '[' && text.front() != '(') ||
      (text.back() != ']' && text.back() != ')'))
    throw std::logic_error("option domain '" + text + "': expected [lo, hi], (lo, hi], [lo, hi) or (lo, hi)");
  Domain d;
  d.lo_open = text.front() == '(';
  d.hi_open = text.back() == ')';
  d.lo = bound(text.substr(1, comma - 1), text);
  d.hi = bound(text.substr(comma + 1, text.size() - comma - 2), text);
  if (!(d.lo <= d.hi)) throw std::logic_error("option domain '" + text + "': lo > hi");
  return d;
}

std::string domainProblem(const std::string& domain, double value) {
  if (parseDomain(domain).contains(value)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", value);
  return "must be in " + domain + ", got " + buf;
}

}  // namespace riskplan::base
